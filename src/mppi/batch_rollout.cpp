#include "dloplan/mppi/batch_rollout.hpp"

#include <omp.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include "common/floating_point.hpp"
#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "mppi/batch_buffers.hpp"
#include "mppi/rollout_kernel.hpp"

namespace dloplan {

namespace {
constexpr int L = kernel::kLanes;

}  // namespace

bool BatchRollout::cpuHasAvx512() {
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512vl") != 0 &&
           __builtin_cpu_supports("avx512dq") != 0 && __builtin_cpu_supports("avx512bw") != 0;
  }();
  return has;
}

// Scratch of one block of lanes; one per thread. Sized by detail::BlockLayout.
struct BatchRollout::Block {
  std::vector<float> x, y, vx, vy, edge_x, edge_y, rest_curvature, bend_weights, friction, coefficients,
      scratch;
  std::vector<double> sums;
  std::vector<float> grasp_starts;

  explicit Block(const detail::BlockLayout& layout)
      : x(lanes(layout.masses)),
        y(x.size()),
        vx(x.size()),
        vy(x.size()),
        edge_x(lanes(layout.edges)),
        edge_y(edge_x.size()),
        rest_curvature(lanes(layout.nodes)),
        bend_weights(rest_curvature.size()),
        friction(L),
        coefficients(lanes(layout.parameters)),
        scratch(lanes(layout.scratch)),
        sums(lanes(detail::BlockLayout::kSums)),
        grasp_starts(lanes(layout.grasp_starts)) {}

  static std::size_t lanes(int per_lane) { return static_cast<std::size_t>(per_lane) * L; }
};

BatchRollout::~BatchRollout() = default;
BatchRollout::BatchRollout(const BatchRollout&) = default;
BatchRollout& BatchRollout::operator=(const BatchRollout&) = default;
BatchRollout::BatchRollout(BatchRollout&&) noexcept = default;
BatchRollout& BatchRollout::operator=(BatchRollout&&) noexcept = default;

BatchRollout::BatchRollout(const RobustProblem& problem, Kernel kernel) : schedule_(problem.schedule()) {
  // Auto: AVX-512 where the CPU has it, unless DLOPLAN_PORTABLE_KERNEL is set (to compare).
  const char* forced = std::getenv("DLOPLAN_PORTABLE_KERNEL");
  const bool portable_forced = forced != nullptr && forced[0] != '\0' && forced[0] != '0';
  avx512_ = cpuHasAvx512() && (kernel == Kernel::kAvx512 || (kernel == Kernel::kAuto && !portable_forced));
  const RodSystem& first = problem.systems().front();
  const RodMaterial& m = first.rod.material();
  masses_ = first.rod.numMasses();
  systems_ = problem.numSystems();
  parameters_ = problem.parameterCount();
  dt_ = static_cast<float>(problem.integrator().dt());
  stiffness_ = static_cast<float>(m.stretch_stiffness);
  inv_mass_ = static_cast<float>(1.0 / m.mass);
  smoothing2_ = static_cast<float>(m.friction_smoothing * m.friction_smoothing);
  weights_ = problem.objective().weights();
  DLOPLAN_ASSERT(problem.integrator().kind() == ModelKind::kFull,
                 "the batch kernel implements the full model only");
  for (int e = 0; e < first.rod.numEdges(); ++e)
    rest_lengths_.push_back(static_cast<float>(first.rod.restLengths()(e)));
  stretch_damping_ = static_cast<float>(m.stretch_damping);
  if (m.bending_damping != 0.0) {
    for (int i = 0; i + 2 < masses_; ++i) {
      damping_weights_.push_back(static_cast<float>(2.0 * m.bending_damping / first.rod.nodeLengths()(i)));
    }
  }
  for (int i = 0; i < masses_; ++i) {
    target_.push_back(problem.objective().target()(0, i));
    target_.push_back(problem.objective().target()(1, i));
  }
  for (int t = 0; t < schedule_.numTimeSteps(); ++t) {
    const ControlSchedule::Instant instant = schedule_.at(t);
    kernel::StepInfo info;
    info.s = static_cast<float>(instant.s);
    if (instant.step >= 0) {
      info.grippers = schedule_.numGrippers(instant.step);
      if (instant.local == 0) info.grasp = instant.step;
      for (int g = 0; g < info.grippers; ++g) {
        info.point[g] =
            schedule_.sequence()[static_cast<std::size_t>(instant.step)].points[static_cast<std::size_t>(g)];
        for (int c = 0; c < 3; ++c)
          info.coefficient[g][c] = schedule_.offset(instant.step, g, c, instant.piece);
      }
    }
    steps_.push_back(info);
    if (problem.limits().hasPositionTerms()) powers_.push_back(ControlSchedule::powers(instant.s));
  }
  for (const RodSystem& s : problem.systems()) {
    DLOPLAN_ASSERT(s.initial.v.isZero(0.0), "the batch kernel starts every system at rest");
    // Systems may differ in α and μ (material perturbations), not in what the kernel shares.
    const RodMaterial& sm = s.rod.material();
    DLOPLAN_ASSERT(sm.mass == m.mass && sm.stretch_stiffness == m.stretch_stiffness &&
                       sm.friction_smoothing == m.friction_smoothing,
                   "systems share mass, stretch stiffness and friction smoothing");
    DLOPLAN_ASSERT(sm.bending_damping == m.bending_damping && sm.stretch_damping == m.stretch_damping,
                   "systems share their damping");
    friction_.push_back(static_cast<float>(sm.friction));
    std::vector<float> weights;
    for (int i = 0; i + 2 < masses_; ++i) {
      // 2 α / l̄ as 2 × float(α / l̄): exact, so the products are those of the reference's order.
      weights.push_back(2.0F * static_cast<float>(sm.bending_stiffness / s.rod.nodeLengths()(i)));
    }
    bend_weights_.push_back(std::move(weights));
    // Perturbed copies are rebuilt with the same rest lengths; they differ only by rounding.
    DLOPLAN_ASSERT(
        (s.rod.restLengths() - first.rod.restLengths()).cwiseAbs().maxCoeff() <= 1e-12 * first.rod.length(),
        "systems share their rest lengths");
    // A system that rests in its initial shape gets that shape's curvature evaluated from the
    // float edges exactly as the kernel will, so that it starts in a float equilibrium too;
    // any other rest shape (a straight one) is rounded as it is.
    const bool rests_initially =
        (Rod::restingIn(s.rod.material(), s.initial.x).restCurvature() - s.rod.restCurvature())
            .cwiseAbs()
            .maxCoeff() <= 1e-12;
    std::vector<float> edges;
    for (int e = 0; e + 1 < masses_; ++e) {
      edges.push_back(static_cast<float>(s.initial.x(0, e + 1) - s.initial.x(0, e)));
      edges.push_back(static_cast<float>(s.initial.x(1, e + 1) - s.initial.x(1, e)));
    }
    std::vector<float> curvature;
    for (int i = 0; i + 2 < masses_; ++i) {
      const auto at = 2 * static_cast<std::size_t>(i);
      curvature.push_back(
          rests_initially ? kernel::kernelCurvature(edges[at], edges[at + 1], edges[at + 2], edges[at + 3])
                          : static_cast<float>(s.rod.restCurvature()(i)));
    }
    rest_curvature_.push_back(std::move(curvature));
    initial_edges_.push_back(std::move(edges));
    initial_x_.push_back(s.initial.x);
  }
  limits_ = problem.limits();
}

void BatchRollout::frameDisplacements(const Eigen::MatrixXf& thetas, int sample, FramePaths& out) const {
  out.displacements.clear();
  out.boxes.assign(static_cast<std::size_t>(schedule_.numSteps()) * kernel::kMaxStepGrippers,
                   Eigen::AlignedBox2d());
  const double h = schedule_.dt();
  for (int k = 0; k < schedule_.numSteps(); ++k) {
    const int grippers = schedule_.numGrippers(k);
    std::array<Eigen::Vector2d, kernel::kMaxStepGrippers> moved;
    moved.fill(Eigen::Vector2d::Zero());
    Eigen::AlignedBox2d* boxes = out.boxes.data() + static_cast<std::ptrdiff_t>(k) * kernel::kMaxStepGrippers;
    for (int t = schedule_.stepStart(k); t < schedule_.stepStart(k + 1); ++t) {
      const kernel::StepInfo& info = steps_[static_cast<std::size_t>(t)];
      const auto& powers = powers_[static_cast<std::size_t>(t)];
      for (int g = 0; g < grippers; ++g) {
        for (int c = 0; c < 2; ++c) {
          const int a0 = info.coefficient[g][c];
          double u = 0.0;
          for (int j = ControlSchedule::kCoefficients; j-- > 0;)
            u += powers[static_cast<std::size_t>(j)] * static_cast<double>(thetas(a0 + j, sample));
          moved[static_cast<std::size_t>(g)](c) += h * u;
        }
      }
      if (limits_.positionsAt(t)) {
        out.displacements.insert(out.displacements.end(), moved.begin(), moved.end());
        for (int g = 0; g < grippers; ++g) boxes[g].extend(moved[static_cast<std::size_t>(g)]);
      }
    }
  }
}

double BatchRollout::positionCost(const FramePaths& paths, int system, const float* starts, int l) const {
  const Eigen::Matrix2Xd& x0 = initial_x_[static_cast<std::size_t>(system)];
  double sum = 0.0;
  std::array<Eigen::Vector2d, kernel::kMaxStepGrippers> start;
  std::array<Eigen::Vector2d, kernel::kMaxStepGrippers> at;
  std::size_t next = 0;
  for (int k = 0; k < schedule_.numSteps(); ++k) {
    const int grippers = schedule_.numGrippers(k);
    const int per_step = schedule_.stepLength(k) / limits_.positionStride();
    bool clear = !limits_.pairTermsAt(k);
    for (int g = 0; g < grippers; ++g) {
      const int p = schedule_.sequence()[static_cast<std::size_t>(k)].points[static_cast<std::size_t>(g)];
      const float* d = starts + (k * kernel::kMaxStepGrippers + g) * 4 * L;
      start[static_cast<std::size_t>(g)] =
          graspFramePosition(x0, p) +
          0.5 * Eigen::Vector2d(static_cast<double>(d[l]) + static_cast<double>(d[2 * L + l]),
                                static_cast<double>(d[L + l]) + static_cast<double>(d[3 * L + l]));
      if (clear) {
        const Eigen::AlignedBox2d& box =
            paths.boxes[static_cast<std::size_t>(k * kernel::kMaxStepGrippers + g)];
        clear = limits_.clearThroughout(k, g,
                                        Eigen::AlignedBox2d(box.min() + start[static_cast<std::size_t>(g)],
                                                            box.max() + start[static_cast<std::size_t>(g)]));
      }
    }
    if (clear) {  // every evaluation of this step would add zero
      next += static_cast<std::size_t>(per_step) * kernel::kMaxStepGrippers;
      continue;
    }
    for (int e = 0; e < per_step; ++e, next += kernel::kMaxStepGrippers) {
      for (int g = 0; g < grippers; ++g)
        at[static_cast<std::size_t>(g)] = start[static_cast<std::size_t>(g)] + paths.displacements[next + g];
      sum += limits_.positionCost(
          k, std::span<const Eigen::Vector2d>(at.data(), static_cast<std::size_t>(grippers)));
    }
  }
  DLOPLAN_ASSERT(next == paths.displacements.size(), "a displacement per evaluation of the position terms");
  return sum;
}

int BatchRollout::usedSystems(int systems) const {
  DLOPLAN_ASSERT(systems >= 0, "a negative number of systems");
  return systems > 0 ? std::min(systems, systems_) : systems_;
}

double BatchRollout::massStepsPerSample(int systems) const {
  return static_cast<double>(masses_) * schedule_.numTimeSteps() * usedSystems(systems);
}

void BatchRollout::runBlock(const Eigen::MatrixXf& thetas, int systems, int first_lane, int lanes,
                            double* lane_costs, std::vector<Eigen::Matrix2Xd>* positions) const {
  const int n = masses_;
  Block b(detail::BlockLayout(n, parameters_, limits_.hasPositionTerms() ? schedule_.numSteps() : 0));
  // Lane l holds (sample, system) = ((first_lane + l) / systems, (first_lane + l) % systems);
  // unused lanes of the last block repeat its last pair.
  for (int l = 0; l < L; ++l) {
    const int lane = first_lane + std::min(l, lanes - 1);
    const int sample = lane / systems;
    const auto system = static_cast<std::size_t>(lane % systems);
    for (int i = 0; i < n; ++i) {
      b.x[static_cast<std::size_t>(i * L + l)] = 0.0F;  // displacements
      b.y[static_cast<std::size_t>(i * L + l)] = 0.0F;
      b.vx[static_cast<std::size_t>(i * L + l)] = 0.0F;
      b.vy[static_cast<std::size_t>(i * L + l)] = 0.0F;
    }
    for (int e = 0; e + 1 < n; ++e) {
      b.edge_x[static_cast<std::size_t>(e * L + l)] = initial_edges_[system][2 * static_cast<std::size_t>(e)];
      b.edge_y[static_cast<std::size_t>(e * L + l)] =
          initial_edges_[system][2 * static_cast<std::size_t>(e) + 1];
    }
    for (int i = 0; i + 2 < n; ++i) {
      b.rest_curvature[static_cast<std::size_t>(i * L + l)] =
          rest_curvature_[system][static_cast<std::size_t>(i)];
      b.bend_weights[static_cast<std::size_t>(i * L + l)] =
          bend_weights_[system][static_cast<std::size_t>(i)];
    }
    b.friction[static_cast<std::size_t>(l)] = friction_[system];
    for (int p = 0; p < parameters_; ++p)
      b.coefficients[static_cast<std::size_t>(p * L + l)] = thetas(p, sample);
  }

  kernel::Shared shared;
  shared.masses = n;
  shared.steps = static_cast<int>(steps_.size());
  shared.h = dt_;
  shared.h_m = dt_ * inv_mass_;
  shared.stiffness = stiffness_;
  shared.smoothing2 = smoothing2_;
  shared.fold = weights_.fold > 0.0;
  shared.rest_lengths = rest_lengths_.data();
  shared.stretch_damping = stretch_damping_;
  shared.damping_weights = damping_weights_.empty() ? nullptr : damping_weights_.data();
  shared.schedule = steps_.data();
  const kernel::Lanes data{b.x.data(),
                           b.y.data(),
                           b.vx.data(),
                           b.vy.data(),
                           b.edge_x.data(),
                           b.edge_y.data(),
                           b.rest_curvature.data(),
                           b.bend_weights.data(),
                           b.friction.data(),
                           b.coefficients.data(),
                           b.scratch.data(),
                           b.sums.data(),
                           b.grasp_starts.empty() ? nullptr : b.grasp_starts.data()};
  {
    // Subnormal floats (below 1.2e-38) arise from the geometric decay of velocities at rest
    // under the smooth friction; flushing them made the kernel about 13 % faster (docs/mppi.md).
    const ScopedFlushSubnormals flush;
    if (avx512_) {
      kernel::avx512::simulate(shared, data);
    } else {
      kernel::portable::simulate(shared, data);
    }
  }

  const RunningWeights r = runningWeights(weights_, schedule_.dt());
  for (int l = 0; l < lanes; ++l) {
    const Eigen::Matrix2Xd& x0 = initial_x_[static_cast<std::size_t>((first_lane + l) % systems)];
    double goal = 0.0;
    bool finite = true;
    for (int i = 0; i < n; ++i) {
      const auto at = static_cast<std::size_t>(i * L + l);
      const double dx = static_cast<double>(b.x[at]) + x0(0, i) - target_[2 * static_cast<std::size_t>(i)];
      const double dy =
          static_cast<double>(b.y[at]) + x0(1, i) - target_[2 * static_cast<std::size_t>(i) + 1];
      goal += dx * dx + dy * dy;
      finite = finite && std::isfinite(b.x[at]) && std::isfinite(b.y[at]) && std::isfinite(b.vx[at]) &&
               std::isfinite(b.vy[at]);
    }
    const double total = weights_.goal * goal + r.velocity * b.sums[static_cast<std::size_t>(l)] +
                         r.acceleration * b.sums[static_cast<std::size_t>(L + l)] +
                         r.control * b.sums[static_cast<std::size_t>(2 * L + l)] +
                         r.fold * b.sums[static_cast<std::size_t>(3 * L + l)];
    lane_costs[l] = (finite && std::isfinite(total)) ? total : std::numeric_limits<double>::infinity();
    if (positions != nullptr) {
      Eigen::Matrix2Xd x(2, n);
      for (int i = 0; i < n; ++i) {
        x(0, i) = static_cast<double>(b.x[static_cast<std::size_t>(i * L + l)]) + x0(0, i);
        x(1, i) = static_cast<double>(b.y[static_cast<std::size_t>(i * L + l)]) + x0(1, i);
      }
      (*positions)[static_cast<std::size_t>(first_lane + l)] = x;
    }
  }  // Apart from the loop above, which stays as it was without limits.
  if (!b.grasp_starts.empty()) {
    FramePaths paths;
    int displaced = -1;  // whose sample's paths those are
    for (int l = 0; l < lanes; ++l) {
      if (!std::isfinite(lane_costs[l])) continue;
      const int lane = first_lane + l;
      if (lane / systems != displaced) {
        displaced = lane / systems;
        frameDisplacements(thetas, displaced, paths);
      }
      lane_costs[l] += positionCost(paths, lane % systems, b.grasp_starts.data(), l);
    }
  }
}

void BatchRollout::evaluate(const Eigen::MatrixXf& thetas, Eigen::VectorXd& costs, int threads,
                            int systems) const {
  DLOPLAN_ASSERT(thetas.rows() == parameters_, "θ samples do not fit the problem");
  const int used = usedSystems(systems);
  const int samples = static_cast<int>(thetas.cols());
  const int lanes = samples * used;
  const int blocks = (lanes + L - 1) / L;
  std::vector<double> lane_costs(static_cast<std::size_t>(blocks) * L);
#pragma omp parallel for schedule(dynamic) num_threads(resolveThreads(threads))
  for (int blk = 0; blk < blocks; ++blk) {
    runBlock(thetas, used, blk * L, std::min(L, lanes - blk * L),
             lane_costs.data() + static_cast<std::ptrdiff_t>(blk) * L, nullptr);
  }
  // The rate terms depend on θ alone: one per sample, each on its own, in parallel.
  std::vector<double> rate_costs(limits_.hasRateTerms() ? static_cast<std::size_t>(samples) : 0U);
  if (!rate_costs.empty()) {
#pragma omp parallel for schedule(static) num_threads(resolveThreads(threads))
    for (int k = 0; k < samples; ++k)
      rate_costs[static_cast<std::size_t>(k)] = limits_.rateCost(thetas.col(k).data());
  }
  costs.resize(samples);
  for (int k = 0; k < samples; ++k) {  // fixed order: independent of threads
    double sum = 0.0;
    for (int i = 0; i < used; ++i) sum += lane_costs[static_cast<std::size_t>(k * used + i)];
    costs(k) = sum / used;
    if (!rate_costs.empty()) costs(k) += rate_costs[static_cast<std::size_t>(k)];
  }
}

void BatchRollout::finalPositions(const Eigen::MatrixXf& thetas,
                                  std::vector<Eigen::Matrix2Xd>& positions) const {
  const int lanes = static_cast<int>(thetas.cols()) * systems_;
  positions.assign(static_cast<std::size_t>(lanes), Eigen::Matrix2Xd());
  std::vector<double> lane_costs(L);
  for (int first = 0; first < lanes; first += L) {
    runBlock(thetas, systems_, first, std::min(L, lanes - first), lane_costs.data(), &positions);
  }
}

}  // namespace dloplan
