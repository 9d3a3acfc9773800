#pragma once

// Internal: the colours of every picture and of the animation page, said once. The pictures
// take them as cairo colours (cairo_picture.hpp's hex), the page as CSS ("#e69f00").

#include <array>
#include <string>

#include <fmt/format.h>

namespace dloplan::render_detail::palette {

// Okabe–Ito's colour-blind-safe hues.
constexpr unsigned kOrange = 0xE69F00;
constexpr unsigned kBlue = 0x0072B2;
constexpr unsigned kGreen = 0x009E73;
constexpr unsigned kVermilion = 0xD55E00;

constexpr unsigned kInk = 0x1E1E1E;  // text, axes, and the rope at its final state
constexpr unsigned kInitial = 0xABABAB;
constexpr unsigned kTarget = kBlue;
constexpr unsigned kEnsemble = 0x3A3A3A;  // the perturbed copies
constexpr unsigned kGhost = 0x5A5A5A;     // intermediate frames
constexpr unsigned kCamera = 0xC51B7D;    // observations (animation)
constexpr unsigned kGrid = 0xE4E4E4;
constexpr unsigned kWorkspace = 0x6B6B6B;  // the workspace's edge and the tint outside it
constexpr unsigned kViolation = 0xD62728;  // where a plan breaks a limit
// One per arm of the task's limits, apart from the steps' hues.
constexpr std::array<unsigned, 4> kArms{0x56B4E9, 0xA6761D, 0x7F7F7F, 0x1B9E77};
// One per grasp step: Okabe–Ito and friends, without the target's blue.
constexpr std::array<unsigned, 8> kSteps{kOrange,  kGreen,   kVermilion, 0xCC79A7,
                                         0x9467BD, 0x8C564B, 0xBCBD22,   0x17BECF};

// "#e69f00"
inline std::string css(unsigned colour) {
  return fmt::format("#{:06x}", colour);
}

}  // namespace dloplan::render_detail::palette
