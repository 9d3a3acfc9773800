#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace dloplan {

struct Task;
struct Plan;

// What a picture of a plan can show (docs/render.md). Layers combine as bit flags.
enum RenderLayer : unsigned {
  kLayerInitial = 1U << 0,   // the initial shape, grey
  kLayerTarget = 1U << 1,    // the target, blue dots
  kLayerFinal = 1U << 2,     // the nominal rope's final shape, solid dark
  kLayerEnsemble = 1U << 3,  // final shapes of the perturbed systems, semi-transparent
  kLayerGrippers = 1U << 4,  // gripper paths per grasp step, numbered where each starts
  kLayerGhosts = 1U << 5,    // intermediate frames of the nominal rope, faint
  kLayerScale = 1U << 6,     // scale bar in centimetres
  kLayerLegend = 1U << 7,
  kLayerLimits = 1U << 8,  // the task's workspace, its arms' reach and the plan's violations
};
inline constexpr unsigned kAllLayers = (1U << 9) - 1;

enum class RenderFormat { kPng, kSvg, kPdf };

struct RenderOptions {
  int width = 1200;  // px (PNG) or pt (SVG, PDF)
  int height = 800;
  unsigned layers = kAllLayers;
};

// "initial,target,final,ensemble,grippers,ghosts,scale,legend,limits" (any subset, any order;
// "all" for every layer) → flags; InputError naming `field` on an unknown or empty name.
unsigned parseRenderLayers(std::string_view list, const std::string& field = "--layers");

// The format from the file name's extension (.png, .svg, .pdf, any case); InputError naming
// `field` otherwise.
RenderFormat renderFormatFor(const std::filesystem::path& path, const std::string& field = "-o");

// The picture of `plan` run under `task`: the nominal rope and the task's optimization
// ensemble rolled out (double precision), drawn into a file's bytes. Deterministic: the same
// input gives the same bytes. InputError when the plan does not fit the task, or for a size
// outside 16 … 16384 ("--width", "--height").
std::string renderPlan(const Task& task, const Plan& plan, const RenderOptions& options, RenderFormat format);

// renderPlan to `path` (format from its extension), written atomically.
void renderPlanToFile(const Task& task, const Plan& plan, const RenderOptions& options,
                      const std::filesystem::path& path);

}  // namespace dloplan
