#include "dloplan/render/convergence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "cairo_picture.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "palette.hpp"

namespace dloplan {

using namespace render_detail;

namespace {

// ---- the records ------------------------------------------------------------------------

struct Curve {
  std::vector<double> x, y;  // y ≤ 0 or non-finite: a gap
  [[nodiscard]] bool empty() const { return x.empty(); }
};

struct SequenceRecord {
  std::string sequence;  // as written, "[[0],[6]]"
  Curve mppi;
  Curve refine;  // x from 0; shifted to the switch when drawn
  bool chosen = false;
};

struct Records {
  std::vector<SequenceRecord> sequences;
  std::size_t chosen = 0;  // into sequences
};

// "[[0],[6,12]]", as the plan file writes the sequence.
std::string sequenceText(const GraspSequence& sequence) {
  std::string out = "[";
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    out += k > 0 ? ",[" : "[";
    for (std::size_t g = 0; g < sequence[k].points.size(); ++g) {
      if (g > 0) out += ',';
      out += std::to_string(sequence[k].points[g]);
    }
    out += "]";
  }
  return out + "]";
}

Records readRecords(const ConvergenceSource& source) {
  const std::string where = source.path.empty() ? source.name : source.path;
  const auto fail = [&](const std::string& problem) {
    throw InputError(where, "stats.sequences: " + problem);
  };
  const std::optional<PlanStats>& stats = source.plan->stats;
  if (!stats || stats->sequences.empty()) {
    fail("missing or empty: the plan has no optimizer records (write it with `dloplan plan`)");
  }
  Records records;
  bool found_chosen = false;
  for (const SequenceStats& entry : stats->sequences) {
    SequenceRecord r;
    r.sequence = sequenceText(entry.sequence);
    if (entry.mppi && !entry.mppi->best_cost.empty()) {
      r.mppi.x.push_back(0.0);
      r.mppi.y.push_back(entry.mppi->initial_cost);
      for (std::size_t i = 0; i < entry.mppi->best_cost.size(); ++i) {
        r.mppi.x.push_back(static_cast<double>(i + 1));
        r.mppi.y.push_back(entry.mppi->best_cost[i]);
      }
    }
    if (entry.refine) {
      r.refine.x.push_back(0.0);
      r.refine.y.push_back(entry.refine->initial_cost);
      for (std::size_t i = 0; i < entry.refine->iterations.size(); ++i) {
        r.refine.x.push_back(static_cast<double>(i + 1));
        r.refine.y.push_back(entry.refine->iterations[i].cost);
      }
    }
    if (r.mppi.empty() && r.refine.empty()) continue;
    if (!found_chosen && stats->chosen >= 0 && entry.index == stats->chosen) {
      r.chosen = true;
      found_chosen = true;
      records.chosen = records.sequences.size();
    }
    records.sequences.push_back(std::move(r));
  }
  if (records.sequences.empty()) {
    fail("no MPPI (mppi.best_cost) or Gauss–Newton (refine.iterations) records");
  }
  if (!found_chosen) {  // no stats.chosen: the refined one, else the first
    const auto it = std::find_if(records.sequences.begin(), records.sequences.end(),
                                 [](const SequenceRecord& r) { return !r.refine.empty(); });
    records.chosen =
        it == records.sequences.end() ? 0 : static_cast<std::size_t>(it - records.sequences.begin());
    records.sequences[records.chosen].chosen = true;
  }
  return records;
}

// ---- drawing ----------------------------------------------------------------------------

constexpr Rgb kInk = hex(palette::kInk);
constexpr Rgb kOtherColour = hex(0x9A9A9A);
constexpr Rgb kMppiColour = hex(palette::kOrange);
constexpr Rgb kRefineColour = hex(palette::kBlue);
constexpr Rgb kCompareColour = hex(palette::kGreen);
constexpr Rgb kGridColour = hex(palette::kGrid);
constexpr Rgb kMinorGridColour = hex(0xF2F2F2);
constexpr Rgb kSwitchColour = hex(0x6A6A6A);

struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

struct Axes {
  Box box;
  double xpad = 0.0;  // room inside the frame left and right of the data
  double xmax = 1.0;
  int dmin = 0, dmax = 1;  // decades of the log axis
  [[nodiscard]] double px(double x) const {
    return box.x0 + xpad + (box.x1 - box.x0 - 2.0 * xpad) * x / xmax;
  }
  [[nodiscard]] double py(double y) const {
    return box.y1 - (box.y1 - box.y0) * (std::log10(y) - dmin) / static_cast<double>(dmax - dmin);
  }
};

bool drawable(double y) {
  return std::isfinite(y) && y > 0.0;
}

struct DrawnCurve {
  const Curve* curve;
  double shift;  // added to x
  Rgb colour;
  double alpha;
  double width;
  bool dots;
};

void strokeCurve(cairo_t* cr, const Axes& axes, const DrawnCurve& c) {
  bool pen_down = false;
  for (std::size_t i = 0; i < c.curve->x.size(); ++i) {
    const double y = c.curve->y[i];
    if (!drawable(y)) {
      pen_down = false;
      continue;
    }
    const double px = axes.px(c.curve->x[i] + c.shift);
    const double py = axes.py(y);
    if (pen_down) {
      cairo_line_to(cr, px, py);
    } else {
      cairo_move_to(cr, px, py);
      pen_down = true;
    }
  }
  setColour(cr, c.colour, c.alpha);
  cairo_set_line_width(cr, c.width);
  cairo_stroke(cr);
  if (!c.dots) return;
  for (std::size_t i = 0; i < c.curve->x.size(); ++i) {
    if (!drawable(c.curve->y[i])) continue;
    cairo_new_sub_path(cr);
    cairo_arc(cr, axes.px(c.curve->x[i] + c.shift), axes.py(c.curve->y[i]), 1.3 * c.width, 0.0, 2.0 * M_PI);
  }
  cairo_fill(cr);
}

// "10" with the exponent raised, its right end at x and its middle at y; returns its width.
double powerOfTen(cairo_t* cr, int exponent, double x, double y, double font, bool draw) {
  const std::string power = exponent < 0 ? fmt::format("−{}", -exponent) : std::to_string(exponent);
  cairo_set_font_size(cr, font);
  const double w10 = textWidth(cr, "10");
  cairo_set_font_size(cr, 0.72 * font);
  const double wexp = textWidth(cr, power);
  if (draw) {
    const double left = x - w10 - wexp;
    cairo_set_font_size(cr, font);
    textLeftMiddle(cr, "10", left, y);
    cairo_set_font_size(cr, 0.72 * font);
    textLeftMiddle(cr, power, left + w10, y - 0.42 * font);
  }
  cairo_set_font_size(cr, font);
  return w10 + wexp;
}

void textRightMiddle(cairo_t* cr, const std::string& text, double x, double y) {
  textLeftMiddle(cr, text, x - textWidth(cr, text), y);
}

struct LegendEntry {
  Rgb colour;
  double alpha;
  double width;
  bool dots;
  std::string text;
};

struct Picture {
  Records records;
  std::vector<Curve> compare;  // at most one: the compared plan's Gauss–Newton curve
  std::string name;
  std::string compare_name;
};

// What the picture shows: its curves back to front, where Gauss–Newton starts, and which phases
// the other sequences have.
struct Plot {
  std::vector<DrawnCurve> curves;
  double switch_x = 0.0;  // after the chosen sequence's MPPI iterations
  int others = 0;         // sequences other than the chosen one
  bool others_mppi = false, others_refine = false;
  bool any_mppi = false, any_refine = false;
};

Plot plotOf(const Picture& pic, double u) {
  const Records& rec = pic.records;
  const SequenceRecord& chosen = rec.sequences[rec.chosen];
  Plot plot;
  // Where Gauss–Newton starts: after the chosen sequence's MPPI iterations (or the longest
  // MPPI record when the chosen one has none).
  plot.switch_x = chosen.mppi.empty() ? 0.0 : chosen.mppi.x.back();
  if (chosen.mppi.empty()) {
    for (const SequenceRecord& r : rec.sequences)
      if (!r.mppi.empty()) plot.switch_x = std::max(plot.switch_x, r.mppi.x.back());
  }

  // What is drawn, back to front.
  for (const SequenceRecord& r : rec.sequences) {
    if (r.chosen) continue;
    ++plot.others;
    if (!r.mppi.empty()) {
      plot.others_mppi = true;
      plot.curves.push_back({&r.mppi, 0.0, kOtherColour, 0.75, 1.2 * u, false});
    }
    if (!r.refine.empty()) {
      plot.others_refine = true;
      plot.curves.push_back({&r.refine, plot.switch_x, kOtherColour, 0.75, 1.2 * u, false});
    }
  }
  for (const Curve& c : pic.compare)
    plot.curves.push_back({&c, plot.switch_x, kCompareColour, 1.0, 2.4 * u, true});
  if (!chosen.mppi.empty()) plot.curves.push_back({&chosen.mppi, 0.0, kMppiColour, 1.0, 2.8 * u, false});
  if (!chosen.refine.empty())
    plot.curves.push_back({&chosen.refine, plot.switch_x, kRefineColour, 1.0, 2.4 * u, true});
  plot.any_refine = plot.others_refine || !chosen.refine.empty() || !pic.compare.empty();
  plot.any_mppi = plot.others_mppi || !chosen.mppi.empty();

  return plot;
}

int decadesOf(const Axes& axes) {
  return axes.dmax - axes.dmin;
}
int decadeStep(const Axes& axes) {
  return std::max(1, static_cast<int>(std::ceil(decadesOf(axes) / 8.0)));
}

// The log axes over every curve, and the frame inside the picture: tick labels and the axis
// titles outside it, the phase labels above it.
Axes axesOf(cairo_t* cr, const Plot& plot, double W, double H, double font, double margin) {
  // Ranges.
  double xmax = 1.0;
  double lo = INFINITY, hi = -INFINITY;
  for (const DrawnCurve& c : plot.curves) {
    for (std::size_t i = 0; i < c.curve->x.size(); ++i) {
      xmax = std::max(xmax, c.curve->x[i] + c.shift);
      if (!drawable(c.curve->y[i])) continue;
      lo = std::min(lo, c.curve->y[i]);
      hi = std::max(hi, c.curve->y[i]);
    }
  }
  Axes axes;
  axes.xmax = xmax;
  if (std::isfinite(lo)) {
    axes.dmin = static_cast<int>(std::floor(std::log10(lo)));
    axes.dmax = static_cast<int>(std::ceil(std::log10(hi)));
  }
  if (axes.dmax <= axes.dmin) axes.dmax = axes.dmin + 1;
  const int decades = decadesOf(axes);
  const int decade_step = decadeStep(axes);

  // Layout: tick labels and the axis titles outside the frame, the phase labels above it.
  double label_w = 0.0;
  for (int d = axes.dmin; d <= axes.dmax; d += decade_step)
    label_w = std::max(label_w, powerOfTen(cr, d, 0, 0, font, false));
  if (decades == 1) {
    cairo_set_font_size(cr, 0.8 * font);
    label_w = std::max(label_w, textWidth(cr, fmt::format("{:g}", 5 * std::pow(10.0, axes.dmin))));
    cairo_set_font_size(cr, font);
  }
  Box& box = axes.box;
  box = {margin + 1.4 * font + label_w + 0.6 * font, margin + 1.8 * font, W - margin - 0.6 * font,
         H - margin - 3.0 * font};
  if (box.x1 - box.x0 < 8.0 || box.y1 - box.y0 < 8.0) box = {0.0, 0.0, W, H};  // too small for all
  axes.xpad = std::min(0.8 * font, 0.05 * (box.x1 - box.x0));

  return axes;
}

// The grid, the ticks, their labels and the axis titles.
void drawGrid(cairo_t* cr, const Axes& axes, double u, double font, double margin) {
  const Box& box = axes.box;
  const double xmax = axes.xmax;
  const int decades = decadesOf(axes);
  const int decade_step = decadeStep(axes);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  if (decade_step == 1 && decades <= 6) {
    setColour(cr, kMinorGridColour);
    cairo_set_line_width(cr, 1.0 * u);
    for (int d = axes.dmin; d < axes.dmax; ++d) {
      for (int m = 2; m <= 9; ++m) {
        const double y = axes.py(m * std::pow(10.0, d));
        cairo_move_to(cr, box.x0, y);
        cairo_line_to(cr, box.x1, y);
      }
    }
    cairo_stroke(cr);
  }
  setColour(cr, kGridColour);
  cairo_set_line_width(cr, 1.0 * u);
  for (int d = axes.dmin; d <= axes.dmax; d += decade_step) {
    const double y = axes.py(std::pow(10.0, d));
    cairo_move_to(cr, box.x0, y);
    cairo_line_to(cr, box.x1, y);
  }
  double xstep = 1.0;
  {
    const double raw = xmax / 8.0;
    const double decade = std::pow(10.0, std::floor(std::log10(std::max(raw, 1.0))));
    for (const double m : {1.0, 2.0, 5.0, 10.0}) {
      xstep = m * decade;
      if (xstep >= raw) break;
    }
  }
  for (double x = 0.0; x <= xmax + 1e-9; x += xstep) {
    cairo_move_to(cr, axes.px(x), box.y0);
    cairo_line_to(cr, axes.px(x), box.y1);
  }
  cairo_stroke(cr);

  setColour(cr, kInk);
  const double tick = 0.35 * font;
  cairo_set_line_width(cr, 1.2 * u);
  for (int d = axes.dmin; d <= axes.dmax; d += decade_step) {
    const double y = axes.py(std::pow(10.0, d));
    cairo_move_to(cr, box.x0 - tick, y);
    cairo_line_to(cr, box.x0, y);
  }
  for (double x = 0.0; x <= xmax + 1e-9; x += xstep) {
    cairo_move_to(cr, axes.px(x), box.y1);
    cairo_line_to(cr, axes.px(x), box.y1 + tick);
  }
  cairo_stroke(cr);
  for (int d = axes.dmin; d <= axes.dmax; d += decade_step) {
    powerOfTen(cr, d, box.x0 - tick - 0.3 * font, axes.py(std::pow(10.0, d)), font, true);
  }
  if (decades == 1) {  // a single decade: some values between its powers of ten, smaller
    cairo_set_font_size(cr, 0.8 * font);
    setColour(cr, hex(0x5A5A5A));
    for (const int m : {2, 3, 5}) {
      const double v = m * std::pow(10.0, axes.dmin);
      textRightMiddle(cr, fmt::format("{:g}", v), box.x0 - tick - 0.3 * font, axes.py(v));
    }
    cairo_set_font_size(cr, font);
    setColour(cr, kInk);
  }
  for (double x = 0.0; x <= xmax + 1e-9; x += xstep) {
    textCentred(cr, fmt::format("{:g}", x), axes.px(x), box.y1 + tick + 0.8 * font);
  }
  textCentred(cr, "iteration", 0.5 * (box.x0 + box.x1), box.y1 + tick + 2.2 * font);
  cairo_save(cr);
  cairo_translate(cr, margin + 0.5 * font, 0.5 * (box.y0 + box.y1));
  cairo_rotate(cr, -M_PI / 2.0);
  textCentred(cr, "cost (log scale)", 0.0, 0.0);
  cairo_restore(cr);
}

// The switch from MPPI to Gauss–Newton and the phase labels.
void drawPhases(cairo_t* cr, const Axes& axes, const Plot& plot, double u, double font) {
  const Box& box = axes.box;
  const bool any_mppi = plot.any_mppi;
  const bool any_refine = plot.any_refine;
  const double switch_x = plot.switch_x;
  const double label_y = box.y0 - 0.85 * font;
  if (any_mppi && any_refine && switch_x > 0.0) {
    const double x = axes.px(switch_x);
    setColour(cr, kSwitchColour);
    cairo_set_line_width(cr, 1.5 * u);
    cairo_move_to(cr, x, box.y0 - 0.2 * font);
    cairo_line_to(cr, x, box.y1);
    strokeDashed(cr, 6.0 * u, 4.0 * u);
    setColour(cr, kInk);
    textRightMiddle(cr, "MPPI", x - 0.5 * font, label_y);
    textLeftMiddle(cr, "Gauss–Newton", x + 0.5 * font, label_y);
  } else {
    setColour(cr, kInk);
    textLeftMiddle(cr, any_mppi ? "MPPI" : "Gauss–Newton", box.x0, label_y);
  }
}

// The curves, inside the frame, and the frame.
void drawCurves(cairo_t* cr, const Axes& axes, const Plot& plot, double u) {
  const Box& box = axes.box;
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_save(cr);
  cairo_rectangle(cr, box.x0, box.y0, box.x1 - box.x0, box.y1 - box.y0);
  cairo_clip(cr);
  for (const DrawnCurve& c : plot.curves) strokeCurve(cr, axes, c);
  cairo_restore(cr);

  setColour(cr, kInk);
  cairo_set_line_width(cr, 1.2 * u);
  cairo_rectangle(cr, box.x0, box.y0, box.x1 - box.x0, box.y1 - box.y0);
  cairo_stroke(cr);
}

std::vector<LegendEntry> legendEntriesOf(const Picture& pic, const Plot& plot, double u) {
  const SequenceRecord& chosen = pic.records.sequences[pic.records.chosen];
  std::vector<LegendEntry> entries;
  if (plot.others > 0) {
    const char* what = plot.others_mppi && plot.others_refine ? ""
                       : plot.others_mppi                     ? "MPPI, "
                                                              : "Gauss–Newton, ";
    entries.push_back({kOtherColour, 0.75, 1.2 * u, false,
                       fmt::format("{}{} other sequence{}", what, plot.others, plot.others > 1 ? "s" : "")});
  }
  if (!chosen.mppi.empty()) {
    entries.push_back(
        {kMppiColour, 1.0, 2.8 * u, false, fmt::format("MPPI, chosen sequence {}", chosen.sequence)});
  }
  if (!chosen.refine.empty()) {
    std::string text = chosen.mppi.empty() ? fmt::format("Gauss–Newton, sequence {}", chosen.sequence)
                                           : "Gauss–Newton after MPPI";
    if (!pic.compare.empty()) text += fmt::format(" ({})", pic.name);
    entries.push_back({kRefineColour, 1.0, 2.4 * u, true, text});
  }
  if (!pic.compare.empty()) {
    entries.push_back(
        {kCompareColour, 1.0, 2.4 * u, true, fmt::format("Gauss–Newton from {}", pic.compare_name)});
  }
  return entries;
}

// The legend, in the corner of the frame that the curves cross least; none where it does not fit.
void drawLegend(cairo_t* cr, const Axes& axes, const Plot& plot, const std::vector<LegendEntry>& entries,
                double u, double font) {
  const Box& box = axes.box;
  const double swatch = 2.6 * font;
  const double row = 1.5 * font;
  const double pad = 0.6 * font;
  double legend_w = 0.0;
  for (const LegendEntry& e : entries) legend_w = std::max(legend_w, textWidth(cr, e.text));
  legend_w += swatch + 0.6 * font + 2.0 * pad;
  const double legend_h = static_cast<double>(entries.size()) * row + 2.0 * pad - (row - font);
  const double inset = 0.6 * font;
  if (entries.empty() || legend_w + 2.0 * inset > box.x1 - box.x0 ||
      legend_h + 2.0 * inset > box.y1 - box.y0) {
    return;
  }
  const std::array<Box, 4> corners{{
      {box.x1 - inset - legend_w, box.y0 + inset, box.x1 - inset, box.y0 + inset + legend_h},
      {box.x1 - inset - legend_w, box.y1 - inset - legend_h, box.x1 - inset, box.y1 - inset},
      {box.x0 + inset, box.y1 - inset - legend_h, box.x0 + inset + legend_w, box.y1 - inset},
      {box.x0 + inset, box.y0 + inset, box.x0 + inset + legend_w, box.y0 + inset + legend_h},
  }};
  std::size_t best = 0;
  int best_hits = std::numeric_limits<int>::max();
  for (std::size_t k = 0; k < corners.size(); ++k) {
    const Box& b = corners[k];
    int hits = 0;
    for (const DrawnCurve& c : plot.curves) {
      for (std::size_t i = 0; i + 1 < c.curve->x.size(); ++i) {
        if (!drawable(c.curve->y[i]) || !drawable(c.curve->y[i + 1])) continue;
        const double ax = axes.px(c.curve->x[i] + c.shift), ay = axes.py(c.curve->y[i]);
        const double bx = axes.px(c.curve->x[i + 1] + c.shift), by = axes.py(c.curve->y[i + 1]);
        for (int s = 0; s <= 16; ++s) {
          const double t = s / 16.0;
          const double x = ax + t * (bx - ax), y = ay + t * (by - ay);
          hits += (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) ? 1 : 0;
        }
      }
    }
    if (hits < best_hits) {
      best_hits = hits;
      best = k;
    }
  }
  const Box& legend = corners[best];
  legendFrame(cr, legend.x0, legend.y0, legend.x1, legend.y1, u);
  double y = legend.y0 + pad + 0.5 * font;
  const double sx0 = legend.x0 + pad;
  const double sx1 = sx0 + swatch;
  for (const LegendEntry& e : entries) {
    cairo_move_to(cr, sx0, y);
    cairo_line_to(cr, sx1, y);
    setColour(cr, e.colour, e.alpha);
    cairo_set_line_width(cr, e.width);
    cairo_stroke(cr);
    if (e.dots) {
      for (const double x : {sx0 + 0.2 * swatch, sx0 + 0.5 * swatch, sx0 + 0.8 * swatch}) {
        cairo_new_sub_path(cr);
        cairo_arc(cr, x, y, 1.3 * e.width, 0.0, 2.0 * M_PI);
      }
      cairo_fill(cr);
    }
    setColour(cr, kInk);
    textLeftMiddle(cr, e.text, sx1 + 0.6 * font, y);
    y += row;
  }
}

void draw(cairo_t* cr, const Picture& pic, const ConvergenceOptions& options) {
  const double W = options.width;
  const double H = options.height;
  const double base = std::min(W, H);
  const double u = std::max(0.6, base / 800.0);
  const double font = std::clamp(base / 42.0, 9.0, 36.0);

  setColour(cr, hex(0xFFFFFF));
  cairo_paint(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, font);

  const Plot plot = plotOf(pic, u);
  const double margin = 1.0 * font;
  const Axes axes = axesOf(cr, plot, W, H, font, margin);
  drawGrid(cr, axes, u, font, margin);
  drawPhases(cr, axes, plot, u, font);
  drawCurves(cr, axes, plot, u);
  drawLegend(cr, axes, plot, legendEntriesOf(pic, plot, u), u, font);
}

}  // namespace

std::string renderConvergence(const ConvergenceSource& plan, const ConvergenceSource* compare,
                              const ConvergenceOptions& options, RenderFormat format) {
  checkSize(options.width, "--width");
  checkSize(options.height, "--height");
  DLOPLAN_ASSERT(plan.plan != nullptr, "renderConvergence: no plan");
  Picture pic;
  pic.records = readRecords(plan);
  pic.name = plan.name;
  if (compare != nullptr) {
    DLOPLAN_ASSERT(compare->plan != nullptr, "renderConvergence: no plan to compare");
    Records other = readRecords(*compare);
    Curve& refine = other.sequences[other.chosen].refine;
    if (refine.empty()) {
      throw InputError(compare->path.empty() ? compare->name : compare->path,
                       "stats.sequences: the chosen sequence has no Gauss–Newton record (refine) to compare");
    }
    pic.compare.push_back(std::move(refine));
    pic.compare_name = compare->name;
  }
  return drawPicture(format, options.width, options.height, [&](cairo_t* cr) { draw(cr, pic, options); });
}

void renderConvergenceToFile(const ConvergenceSource& plan, const ConvergenceSource* compare,
                             const ConvergenceOptions& options, const std::filesystem::path& path) {
  const RenderFormat format = renderFormatFor(path);
  writeFileAtomically(path, renderConvergence(plan, compare, options, format));
}

}  // namespace dloplan
