#include "dloplan/render/sweep.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "cairo_picture.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "palette.hpp"

namespace dloplan {

using namespace render_detail;

namespace {

constexpr Rgb kInk = hex(palette::kInk);
constexpr Rgb kGrid = hex(palette::kGrid);
// Okabe–Ito: the first curve blue, a compared one orange, then green and vermilion.
constexpr std::array<Rgb, 4> kCurveColours = {hex(palette::kBlue), hex(palette::kOrange),
                                              hex(palette::kGreen), hex(palette::kVermilion)};

struct Panel {
  double x0, y0, x1, y1;  // frame, px
  int dmin, dmax;         // x decades
  double ylo, yhi;        // y range (log10 of it when `log`)
  bool log = false;
  [[nodiscard]] double px(double sigma) const {
    return x0 + (std::log10(sigma) - dmin) / (dmax - dmin) * (x1 - x0);
  }
  [[nodiscard]] double py(double y) const {
    const double v = log ? std::log10(y) : y;
    return y1 - (v - ylo) / (yhi - ylo) * (y1 - y0);
  }
};

std::string decadeLabel(int d) {
  return d == 0 ? "1" : (d == -1 ? "0.1" : fmt::format("1e{}", d));
}

void drawFrame(cairo_t* cr, const Panel& p, double u, double font, const std::string& title,
               const std::vector<std::pair<double, std::string>>& yticks, bool xlabels) {
  setColour(cr, kGrid);
  cairo_set_line_width(cr, 1.0 * u);
  for (int d = p.dmin; d <= p.dmax; ++d) {
    cairo_move_to(cr, p.px(std::pow(10.0, d)), p.y0);
    cairo_line_to(cr, p.px(std::pow(10.0, d)), p.y1);
  }
  for (const auto& [y, label] : yticks) {
    cairo_move_to(cr, p.x0, p.py(y));
    cairo_line_to(cr, p.x1, p.py(y));
  }
  cairo_stroke(cr);
  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.2 * u);
  cairo_rectangle(cr, p.x0, p.y0, p.x1 - p.x0, p.y1 - p.y0);
  cairo_stroke(cr);
  cairo_set_font_size(cr, font);
  for (const auto& [y, label] : yticks) {
    textLeftMiddle(cr, label, p.x0 - 0.5 * font - textWidth(cr, label), p.py(y));
  }
  if (xlabels) {
    for (int d = p.dmin; d <= p.dmax; ++d)
      textCentred(cr, decadeLabel(d), p.px(std::pow(10.0, d)), p.y1 + font);
  }
  textLeftMiddle(cr, title, p.x0, p.y0 - 0.8 * font);
}

void drawCurve(cairo_t* cr, const Panel& p, const SweepCurve& c, Rgb colour, double u,
               double (*value)(const SweepPoint&)) {
  bool pen = false;
  for (const SweepPoint& s : c.points) {
    const double v = value(s);
    if (!std::isfinite(v) || (p.log && !(v > 0.0))) {
      pen = false;
      continue;
    }
    if (pen) {
      cairo_line_to(cr, p.px(s.perturbation_std), p.py(v));
    } else {
      cairo_move_to(cr, p.px(s.perturbation_std), p.py(v));
      pen = true;
    }
  }
  setColour(cr, colour);
  cairo_set_line_width(cr, 2.4 * u);
  cairo_stroke(cr);
  for (const SweepPoint& s : c.points) {
    const double v = value(s);
    if (!std::isfinite(v) || (p.log && !(v > 0.0))) continue;
    cairo_new_sub_path(cr);
    cairo_arc(cr, p.px(s.perturbation_std), p.py(v), 3.2 * u, 0.0, 2.0 * M_PI);
  }
  cairo_fill(cr);
}

double successPercent(const SweepPoint& s) {
  return 100.0 * s.result.success_rate;
}
double meanCost(const SweepPoint& s) {
  return s.result.mean_terminal_cost;
}

void draw(cairo_t* cr, std::span<const SweepCurve> curves, const SweepPlotOptions& options) {
  const double W = options.width;
  const double H = options.height;
  const double u = std::max(0.6, std::min(W, H) / 800.0);
  const double font = std::clamp(std::min(W, H) / 42.0, 9.0, 36.0);
  setColour(cr, hex(0xFFFFFF));
  cairo_paint(cr);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);

  double smin = INFINITY, smax = -INFINITY, cmin = INFINITY, cmax = -INFINITY;
  double tolerance = 0.01;
  for (const SweepCurve& c : curves) {
    for (const SweepPoint& s : c.points) {
      smin = std::min(smin, s.perturbation_std);
      smax = std::max(smax, s.perturbation_std);
      tolerance = s.result.tolerance;
      if (std::isfinite(s.result.mean_terminal_cost) && s.result.mean_terminal_cost > 0.0) {
        cmin = std::min(cmin, s.result.mean_terminal_cost);
        cmax = std::max(cmax, s.result.mean_terminal_cost);
      }
    }
  }
  if (!std::isfinite(smin)) smin = smax = 0.1;
  if (!std::isfinite(cmin)) cmin = cmax = 1.0;
  const int dmin = static_cast<int>(std::floor(std::log10(smin)));
  const int dmax = std::max(dmin + 1, static_cast<int>(std::ceil(std::log10(smax))));
  const int cdmin = static_cast<int>(std::floor(std::log10(cmin)));
  const int cdmax = std::max(cdmin + 1, static_cast<int>(std::ceil(std::log10(cmax))));

  const double left = 4.5 * font;
  const double right = W - 1.5 * font;
  const double legend_h = 1.6 * font * static_cast<double>(curves.size());
  const double top = 2.2 * font + legend_h;
  const double bottom = H - 3.2 * font;
  const double gap = 3.0 * font;
  const double panel_h = std::max(8.0, 0.5 * (bottom - top - gap));
  Panel success{left, top, right, top + panel_h, dmin, dmax, 0.0, 100.0, false};
  Panel cost{left,
             top + panel_h + gap,
             right,
             top + 2.0 * panel_h + gap,
             dmin,
             dmax,
             static_cast<double>(cdmin),
             static_cast<double>(cdmax),
             true};

  drawFrame(cr, success, u, font, fmt::format("ropes within {:g} mm RMS of the target (%)", 1e3 * tolerance),
            {{0.0, "0"}, {25.0, "25"}, {50.0, "50"}, {75.0, "75"}, {100.0, "100"}}, false);
  std::vector<std::pair<double, std::string>> cost_ticks;
  for (int d = cdmin; d <= cdmax; ++d) {
    cost_ticks.emplace_back(std::pow(10.0, d), decadeLabel(d));
    // Two decades or fewer: 2 and 5 between the powers of ten.
    if (d < cdmax && cdmax - cdmin <= 2) {
      for (const int m : {2, 5})
        cost_ticks.emplace_back(m * std::pow(10.0, d), fmt::format("{:g}", m * std::pow(10.0, d)));
    }
  }
  drawFrame(cr, cost, u, font, "mean terminal cost (log scale)", cost_ticks, true);
  textCentred(cr, "perturbation std of the initial edge directions σ (rad, log scale)", 0.5 * (left + right),
              H - 1.2 * font);

  for (std::size_t k = 0; k < curves.size(); ++k) {
    const Rgb colour = kCurveColours[k % kCurveColours.size()];
    cairo_save(cr);
    drawCurve(cr, success, curves[k], colour, u, successPercent);
    drawCurve(cr, cost, curves[k], colour, u, meanCost);
    cairo_restore(cr);
    const double y = 1.0 * font + 1.6 * font * static_cast<double>(k);
    setColour(cr, colour);
    cairo_set_line_width(cr, 2.4 * u);
    cairo_move_to(cr, left, y);
    cairo_line_to(cr, left + 2.0 * font, y);
    cairo_stroke(cr);
    setColour(cr, kInk);
    textLeftMiddle(cr, curves[k].name, left + 2.6 * font, y);
  }
}

}  // namespace

std::string renderSweep(std::span<const SweepCurve> curves, const SweepPlotOptions& options,
                        RenderFormat format) {
  checkSize(options.width, "--width");
  checkSize(options.height, "--height");
  return drawPicture(format, options.width, options.height, [&](cairo_t* cr) { draw(cr, curves, options); });
}

void renderSweepToFile(std::span<const SweepCurve> curves, const SweepPlotOptions& options,
                       const std::filesystem::path& path) {
  writeFileAtomically(path, renderSweep(curves, options, renderFormatFor(path, "--plot")));
}

}  // namespace dloplan
