#include "planner_output.hpp"
#include "reporting.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::cli {

namespace {

// (A lock-free atomic store is async-signal-safe.)
std::atomic<bool> g_interrupted{false};
extern "C" void onInterrupt(int /*signal*/) {
  g_interrupted.store(true);
}

std::string sequenceText(const GraspSequence& sequence) {
  std::string out = "[";
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    out += (k > 0 ? ", [" : "[");
    for (std::size_t g = 0; g < sequence[k].points.size(); ++g) {
      out += (g > 0 ? ", " : "") + std::to_string(sequence[k].points[g]);
    }
    out += "]";
  }
  return out + "]";
}

// What the plan chose and how it got there, on stderr.
void printReport(const PlannerSummary& summary, const PlanningTask& planning, const PlanOutput& output) {
  const SequenceOutcome& best = summary.best();
  fmt::print(stderr, "dloplan: chose {} of {} sequences: {}\n", summary.chosen + 1, summary.sequences.size(),
             sequenceText(best.sequence));
  if (!summary.beam.empty()) {
    std::string stages;
    for (const BeamStage& stage : summary.beam) {
      stages += fmt::format("{}{} of {} {}-step prefixes", stages.empty() ? "" : ", ", stage.kept.size(),
                            stage.prefixes.size(), stage.length);
    }
    const auto searched = std::count_if(summary.sequences.begin(), summary.sequences.end(),
                                        [](const SequenceOutcome& o) { return o.coarse; });
    fmt::print(stderr, "dloplan: beam search kept {}; MPPI searched {} of the {} sequences\n", stages,
               searched, summary.sequences.size());
  }
  const auto chosen = static_cast<std::size_t>(summary.chosen);
  const bool warm = chosen < planning.warm_starts.size() && planning.warm_starts[chosen].size() != 0;
  // The beam search starts a sequence from its prefix's control.
  std::string stages = fmt::format("cost {:.6g} at {}", best.initial_cost,
                                   warm                   ? "the plan's own controls"
                                   : summary.beam.empty() ? "zero control"
                                                          : "its prefix's control");
  // With a duration range every cost includes the time term (docs/limits.md).
  if (best.coarse) stages += fmt::format(", {:.6g} after MPPI", best.mppi.final_cost + best.time_cost);
  if (best.refined) {
    stages += fmt::format(", {:.6g} after Gauss–Newton (goal term {:.6g}; {})",
                          best.refine.final_cost + best.time_cost, best.refine.final_terms.goal,
                          toString(best.refine.termination));
  }
  fmt::print(stderr, "dloplan: {}\n", stages);
  if (planning.decidesDurations()) {
    fmt::print(stderr, "dloplan: step durations {} s, chosen among {} s (time term {:.6g} of the cost)\n",
               fmt::join(best.durations, ", "), fmt::join(planning.durationLevels(), ", "), best.time_cost);
  }
  if (best.coarse) {
    // The screened candidates, best MPPI cost first.
    std::vector<const SequenceOutcome*> screened;
    for (const SequenceOutcome& o : summary.sequences) {
      if (o.refined && &o != &best) screened.push_back(&o);
    }
    std::sort(screened.begin(), screened.end(), [](const SequenceOutcome* a, const SequenceOutcome* b) {
      return a->mppi.final_cost < b->mppi.final_cost;
    });
    std::string others;
    for (const SequenceOutcome* o : screened) {
      others += fmt::format(
          "{}{} {:.6g} → {:.6g} ({} it{})", others.empty() ? "" : ", ", sequenceText(o->sequence),
          o->mppi.final_cost + o->time_cost, o->refine.final_cost + o->time_cost, o->refine.iterations.size(),
          std::isfinite(o->validation_cost) ? fmt::format(", held-out {:.6g}", o->validation_cost)
                                            : std::string());
    }
    if (!screened.empty()) {
      fmt::print(stderr, "dloplan: also screened (MPPI → Gauss–Newton): {}\n", others);
    }
  }
  fmt::print(stderr,
             "dloplan: coarse {:.2f} s ({:.3g} mass-steps), refine {:.2f} s, total {:.2f} s; wrote {}\n",
             summary.coarse_seconds, summary.rollout_mass_steps, summary.refine_seconds,
             summary.total_seconds, output.path);
  if (output.processes != nullptr && output.processes->distributed()) {
    const ProcessGroup::Traffic& traffic = output.processes->traffic();
    fmt::print(stderr,
               "dloplan: {} processes: {} collective calls, {:.3g} MB received by rank 0, {:.2f} s in them\n",
               output.processes->size(), traffic.collectives, 1e-6 * traffic.bytes_received, traffic.seconds);
  }
}

}  // namespace

const std::atomic<bool>* catchInterrupts() {
  g_interrupted.store(false);
  struct sigaction action {};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  return &g_interrupted;
}

// The progress lines on stderr: every coarse-search run and beam stage (on a terminal as one
// line that updates itself, otherwise the last of each round), every refinement iteration on
// a terminal, the screened candidates and the sequences done.
std::function<void(const PlannerEvent&, const PlanningTask&)> progressPrinter(bool quiet) {
  const bool terminal = !quiet && ::isatty(STDERR_FILENO) != 0;
  return [quiet, terminal](const PlannerEvent& e, const PlanningTask& planning) {
    if (quiet) return;
    const std::string& seq = sequenceText(planning.sequences[static_cast<std::size_t>(e.sequence)]);
    if (e.kind == PlannerEvent::Kind::kRefineIteration) {
      if (!terminal) return;
      fmt::print(stderr,
                 "refine {}/{} {}  it {:3d}  cost {:.6g}  |g| {:.3g}  step {:.3g}  λ {:.2g}  {:.1f} s\n",
                 e.sequence + 1, e.num_sequences, seq, e.iteration.iteration, e.iteration.cost,
                 e.iteration.gradient_norm, e.iteration.step_norm, e.iteration.damping, e.elapsed_seconds);
    } else if (e.kind == PlannerEvent::Kind::kCoarseDone || e.kind == PlannerEvent::Kind::kPrefixDone) {
      // Runs of this round (successive halving) or beam stage, and the time left of it at the
      // pace of the runs so far.
      const double remaining = e.round_seconds / e.searched * (e.to_search - e.searched);
      const bool last = e.searched == e.to_search;
      if (!terminal && !last) return;
      const char* start = terminal ? "\r\033[K" : "";
      const char* end = terminal && !last ? "" : "\n";
      if (e.kind == PlannerEvent::Kind::kPrefixDone) {
        const GraspSequence& full = planning.sequences[static_cast<std::size_t>(e.sequence)];
        const GraspSequence prefix(full.begin(), full.begin() + e.prefix_length);
        fmt::print(
            stderr,
            "{}beam stage {}/{} [{}/{}] {}  cost {:.6g}  {:.1f} s elapsed, ~{:.0f} s left in the stage{}",
            start, e.prefix_length, e.num_stages, e.searched, e.to_search, sequenceText(prefix),
            e.sequence_cost, e.elapsed_seconds, remaining, end);
      } else {
        fmt::print(stderr,
                   "{}coarse [{}/{}] {}  cost {:.6g}  best {:.6g}  {:.1f} s elapsed, ~{:.0f} s left{}", start,
                   e.searched, e.to_search, seq, e.sequence_cost, e.best_cost, e.elapsed_seconds, remaining,
                   end);
      }
    } else if (e.kind == PlannerEvent::Kind::kScreened) {
      const double held_out = e.validation_cost;
      fmt::print(stderr,
                 "screened {}/{}: sequence {}/{} {}  cost {:.6g}{} after {} iterations  {:.1f} s elapsed\n",
                 e.candidate + 1, e.num_candidates, e.sequence + 1, e.num_sequences, seq, e.sequence_cost,
                 std::isfinite(held_out) ? fmt::format(" (held-out {:.6g})", held_out) : std::string(),
                 e.iteration.iteration, e.elapsed_seconds);
    } else {
      fmt::print(stderr, "sequence {}/{} {} done: cost {:.6g} (best {:.6g}), {:.1f} s elapsed\n",
                 e.sequence + 1, e.num_sequences, seq, e.sequence_cost, e.best_cost, e.elapsed_seconds);
    }
  };
}

PlanControl planControl(const std::string& task_path, bool quiet, const ProcessGroup& processes) {
  PlanControl control;
  control.progress = progressPrinter(quiet);
  control.processes = &processes;
  control.task_source = task_path;
  control.interrupt = catchInterrupts();
  return control;
}

int writePlanOutcome(const PlanOutcome& outcome, const PlanningTask& planning, const PlanOutput& output,
                     const std::function<void()>& after_writing) {
  const bool leader = output.processes == nullptr || output.processes->leader();
  // 130 after a signal (as a shell reports SIGINT); a time limit is a normal end.
  const bool interrupted = outcome.status == CommandStatus::kInterrupted;
  const int stopped_exit = interrupted ? 130 : 0;
  if (!outcome.hasResult()) {
    if (leader) fmt::print(stderr, "dloplan: error: {}\n", outcome.error);
    return interrupted ? 130 : 3;
  }
  if (!leader) return stopped_exit;  // the same plan as the leader's, which writes it
  writeFileAtomically(output.path, planToJson(*outcome.plan));
  if (after_writing) after_writing();
  printWarnings(outcome.warnings, output.quiet);
  if (!output.render.empty()) {
    if (isAnimationPath(output.render)) {
      renderAnimationToFile(*output.render_task, *outcome.plan, AnimationOptions{}, output.render);
    } else {
      renderPlanToFile(*output.render_task, *outcome.plan, RenderOptions{}, output.render);
    }
    if (!output.quiet) fmt::print(stderr, "dloplan: wrote {}\n", output.render);
  }
  if (!output.quiet) printReport(outcome.summary, planning, output);
  return stopped_exit;
}

}  // namespace dloplan::cli
