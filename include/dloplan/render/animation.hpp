#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan {

struct Task;
struct Plan;

struct AnimationOptions {
  double fps = 50.0;             // frames per second of simulated time, 1 … 1000
  unsigned layers = kAllLayers;  // which overlays start switched on (docs/render.md)
};

// What a camera saw of the rope, drawn as crosses from the time it was taken until the next one.
struct AnimationObservation {
  int step = 0;             // the time step at which it was taken
  Eigen::Matrix2Xd points;  // any number of points along the rope
};

// The frames an animation shows: the nominal rope and the task's optimization ensemble rolled
// out (double precision, the systems `renderPlan` draws), sampled every `frame_steps` time
// steps, the final state always included.
struct Animation {
  std::string description;  // the task's
  double dt = 0.0;
  int frame_steps = 1;     // time steps between frames (the last frame may be closer)
  std::vector<int> steps;  // time step of each frame: 0, frame_steps, …, the last one
  [[nodiscard]] double time(std::size_t frame) const { return steps[frame] * dt; }
  // [system][frame]: system 0 is the nominal rope. A system that diverged has fewer frames:
  // those before it diverged.
  std::vector<std::vector<Eigen::Matrix2Xd>> systems;
  std::vector<bool> diverged;
  Eigen::Matrix2Xd initial;  // the nominal rope at t = 0
  Eigen::Matrix2Xd target;
  GraspSequence sequence;
  std::vector<double> durations;  // s, per grasp step
  std::vector<int> step_starts;   // each step's first time step, and where the grasping ends
  double settle = 0.0;            // s after the last step
  double perturbation_std = 0.0;
  unsigned layers = kAllLayers;
  // Optional, for a closed-loop run (bench/closed_loop.sh): the camera's observations, and the
  // legend's names for system 0 and the others when they are not the nominal rope and its
  // perturbed copies. Left empty, the page is the same as without these fields.
  std::vector<AnimationObservation> observations;
  std::string rope_label;
  std::string others_label;
  // The task's limits, drawn behind the rope when it has any: the workspace (a convex polygon,
  // m), each arm's reach as closed loops (even-odd) with its base, and the arm of each gripper
  // of each step by name. Left empty, the page is the same as without these fields.
  struct ArmReach {
    std::string name;
    Eigen::Vector2d base = Eigen::Vector2d::Zero();
    std::vector<std::vector<Eigen::Vector2d>> loops;
  };
  std::vector<Eigen::Vector2d> workspace;
  std::vector<ArmReach> arms;
  std::vector<std::vector<std::string>> step_arms;
};

// InputError("--fps", ...) for an fps outside 1 … 1000.
void checkAnimationOptions(const AnimationOptions& options);

// The nominal and perturbed rollouts of `plan` under `task`, sampled at about options.fps.
// InputError when the plan does not fit the task, or for an fps outside 1 … 1000 ("--fps").
Animation buildAnimation(const Task& task, const Plan& plan, const AnimationOptions& options = {});

// One self-contained HTML page (inline script and style, nothing fetched) that plays the
// animation: play/pause, time slider, speed, overlays on/off. Positions are written in units
// of 0.1 mm. Deterministic: the same animation gives the same bytes.
std::string animationHtml(const Animation& animation);

// Whether `path` names an animation (.html or .htm, any case).
bool isAnimationPath(const std::filesystem::path& path);

// animationHtml(buildAnimation(...)) to `path`, written atomically.
void renderAnimationToFile(const Task& task, const Plan& plan, const AnimationOptions& options,
                           const std::filesystem::path& path);

}  // namespace dloplan
