#pragma once

// Internal helpers shared by the pictures in src/render/ (a plan, a convergence plot): colours,
// text placement, and drawing into PNG / SVG / PDF bytes deterministically.

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::render_detail {

struct Rgb {
  double r, g, b;
};
constexpr Rgb hex(unsigned v) {
  return {((v >> 16) & 0xFF) / 255.0, ((v >> 8) & 0xFF) / 255.0, (v & 0xFF) / 255.0};
}

inline void setColour(cairo_t* cr, Rgb c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}

// Strokes the current path dashed (`on`, `off` long), and leaves the dash off again.
inline void strokeDashed(cairo_t* cr, double on, double off) {
  const std::array<double, 2> dashes{on, off};
  cairo_set_dash(cr, dashes.data(), 2, 0.0);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0.0);
}

// A legend's box: white, a little transparent, with a grey border of line unit u.
inline void legendFrame(cairo_t* cr, double x0, double y0, double x1, double y1, double u) {
  cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
  setColour(cr, hex(0xFFFFFF), 0.92);
  cairo_fill_preserve(cr);
  setColour(cr, hex(0xC8C8C8));
  cairo_set_line_width(cr, 1.0 * u);
  cairo_stroke(cr);
}

inline double textWidth(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e.x_advance;
}

// Text with its left end at x and its middle (of the capitals) at y.
inline void textLeftMiddle(cairo_t* cr, const std::string& text, double x, double y) {
  cairo_font_extents_t f;
  cairo_font_extents(cr, &f);
  cairo_move_to(cr, x, y + 0.5 * (f.ascent - f.descent));
  cairo_show_text(cr, text.c_str());
}

// Text whose ink box is centred on (x, y).
inline void textCentred(cairo_t* cr, const std::string& text, double x, double y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_move_to(cr, x - e.x_bearing - 0.5 * e.width, y - e.y_bearing - 0.5 * e.height);
  cairo_show_text(cr, text.c_str());
}

inline cairo_status_t appendTo(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// cairo names an SVG's surfaces by a process-wide counter ("surface63"); renumber them in order
// of appearance so that the same picture is the same bytes however many came before it.
inline std::string renumberSvgSurfaces(const std::string& svg) {
  static constexpr std::string_view kWord = "surface";
  std::vector<std::string> seen;
  std::string out;
  out.reserve(svg.size());
  std::size_t at = 0;
  while (true) {
    const std::size_t hit = svg.find(kWord, at);
    if (hit == std::string::npos) break;
    std::size_t end = hit + kWord.size();
    while (end < svg.size() && std::isdigit(static_cast<unsigned char>(svg[end]))) ++end;
    const bool named = end > hit + kWord.size() && hit > 0 && (svg[hit - 1] == '"' || svg[hit - 1] == '#');
    out.append(svg, at, hit - at);
    if (named) {
      const std::string number = svg.substr(hit + kWord.size(), end - hit - kWord.size());
      auto it = std::find(seen.begin(), seen.end(), number);
      if (it == seen.end()) it = seen.insert(seen.end(), number);
      out += fmt::format("{}{}", kWord, (it - seen.begin()) + 1);
    } else {
      out.append(svg, hit, end - hit);
    }
    at = end;
  }
  out.append(svg, at, std::string::npos);
  return out;
}

inline void checkSize(int value, const char* field) {
  constexpr int kMin = 16;
  constexpr int kMax = 16384;
  if (value < kMin || value > kMax) {
    throw InputError(field, fmt::format("must be between {} and {} pixels, got {}", kMin, kMax, value));
  }
}

inline void check(cairo_status_t status, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS) {
    throw std::runtime_error(fmt::format("cairo: {}: {}", what, cairo_status_to_string(status)));
  }
}

// A width × height picture drawn by `draw`, as a file's bytes: PNG (px), SVG (px) or PDF (pt).
// Deterministic: the PDF has no creation date, the SVG's surface ids are renumbered.
inline std::string drawPicture(RenderFormat format, int width, int height,
                               const std::function<void(cairo_t*)>& draw) {
  std::string bytes;
  cairo_surface_t* surface = nullptr;
  switch (format) {
    case RenderFormat::kPng:
      surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
      break;
    case RenderFormat::kSvg:
      surface = cairo_svg_surface_create_for_stream(appendTo, &bytes, width, height);
      cairo_svg_surface_set_document_unit(surface, CAIRO_SVG_UNIT_PX);
      break;
    case RenderFormat::kPdf:
      surface = cairo_pdf_surface_create_for_stream(appendTo, &bytes, width, height);
      // cairo stamps the current time by default; an empty date leaves it out.
      cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATE_DATE, "");
      cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATOR, "dloplan " DLOPLAN_VERSION);
      break;
  }
  const std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> owned(surface,
                                                                                 cairo_surface_destroy);
  check(cairo_surface_status(surface), "cannot create the picture");
  {
    const std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface), cairo_destroy);
    draw(cr.get());
    check(cairo_status(cr.get()), "drawing failed");
  }
  if (format == RenderFormat::kPng) {
    cairo_surface_flush(surface);
    check(cairo_surface_write_to_png_stream(surface, appendTo, &bytes), "cannot encode the PNG");
  } else {
    cairo_surface_finish(surface);
    check(cairo_surface_status(surface), "cannot finish the picture");
    if (format == RenderFormat::kSvg) bytes = renumberSvgSurfaces(bytes);
  }
  return bytes;
}

}  // namespace dloplan::render_detail
