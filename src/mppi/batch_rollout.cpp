#include "dloplan/mppi/batch_rollout.hpp"

#include <omp.h>

#include <cmath>
#include <limits>

#include "dloplan/common/error.hpp"

namespace dloplan {

namespace {
constexpr int L = BatchRollout::kLanes;

// A lane array: one float per lane, aligned for a 512-bit register.
struct alignas(64) Lanes {
  float v[L];
};

// sin and cos of the small per-step rotation Δt ω by Taylor series: exact in float for
// |Δt ω| < 0.3 (error < θ⁷/5040), i.e. |ω| < 300 rad/s at Δt = 1 ms, and vectorizes.
inline void smallRotation(float angle, float& c, float& s) {
  const float a2 = angle * angle;
  c = 1.0F - a2 * (0.5F - a2 * (1.0F / 24.0F - a2 * (1.0F / 720.0F)));
  s = angle * (1.0F - a2 * (1.0F / 6.0F - a2 * (1.0F / 120.0F - a2 * (1.0F / 5040.0F))));
}
}  // namespace

// Scratch of one block of lanes; one per thread.
struct BatchRollout::Block {
  std::vector<Lanes> x, y, vx, vy, fx, fy;   // per mass
  std::vector<Lanes> ex, ey, len, inv_len2;  // per edge
  std::vector<Lanes> rest_curvature;         // per interior node
  std::vector<Lanes> coefficients;           // per θ entry
  Lanes velocity{}, acceleration{}, control{}, fold{};
  double cost[L][5] = {};  // goal, velocity, acceleration, control, fold

  explicit Block(int n, int parameters)
      : x(n),
        y(n),
        vx(n),
        vy(n),
        fx(n),
        fy(n),
        ex(n - 1),
        ey(n - 1),
        len(n - 1),
        inv_len2(n - 1),
        rest_curvature(n - 2),
        coefficients(static_cast<std::size_t>(parameters)) {}
};

BatchRollout::BatchRollout(const RobustProblem& problem) : schedule_(problem.schedule()) {
  const RodSystem& first = problem.systems().front();
  const RodMaterial& m = first.rod.material();
  masses_ = first.rod.numMasses();
  systems_ = problem.numSystems();
  parameters_ = problem.parameterCount();
  dt_ = static_cast<float>(problem.integrator().dt());
  stiffness_ = static_cast<float>(m.stretch_stiffness);
  inv_mass_ = static_cast<float>(1.0 / m.mass);
  friction_ = static_cast<float>(m.friction);
  smoothing2_ = static_cast<float>(m.friction_smoothing * m.friction_smoothing);
  weights_ = problem.objective().weights();
  DLOPLAN_ASSERT(problem.integrator().terms().size() == 3, "the batch kernel implements the full model only");
  for (int e = 0; e < first.rod.numEdges(); ++e)
    rest_lengths_.push_back(static_cast<float>(first.rod.restLengths()(e)));
  for (int i = 0; i + 2 < masses_; ++i) {
    bend_weights_.push_back(static_cast<float>(m.bending_stiffness / first.rod.nodeLengths()(i)));
  }
  // Coordinates relative to the nominal rope's first mass: float keeps its precision wherever
  // the task sits on the table.
  origin_ = first.initial.x.col(0);
  for (int i = 0; i < masses_; ++i) {
    target_.push_back(problem.objective().target()(0, i) - origin_.x());
    target_.push_back(problem.objective().target()(1, i) - origin_.y());
  }
  for (const RodSystem& s : problem.systems()) {
    DLOPLAN_ASSERT(s.initial.v.isZero(0.0), "the batch kernel starts every system at rest");
    // Perturbed copies are rebuilt with the same rest lengths; they differ only by rounding.
    DLOPLAN_ASSERT(
        (s.rod.restLengths() - first.rod.restLengths()).cwiseAbs().maxCoeff() <= 1e-12 * first.rod.length(),
        "systems share their rest lengths");
    std::vector<float> curvature;
    for (int i = 0; i + 2 < masses_; ++i) curvature.push_back(static_cast<float>(s.rod.restCurvature()(i)));
    rest_curvature_.push_back(std::move(curvature));
    std::vector<float> x;
    for (int i = 0; i < masses_; ++i) {
      x.push_back(static_cast<float>(s.initial.x(0, i) - origin_.x()));
      x.push_back(static_cast<float>(s.initial.x(1, i) - origin_.y()));
    }
    initial_x_.push_back(std::move(x));
  }
}

double BatchRollout::massStepsPerSample() const {
  return static_cast<double>(masses_) * schedule_.numTimeSteps() * systems_;
}

void BatchRollout::runBlock(const Eigen::MatrixXf& thetas, int first_lane, int lanes, double* lane_costs,
                            std::vector<Eigen::Matrix2Xd>* positions) const {
  const int n = masses_;
  Block b(n, parameters_);
  // Lane l holds (sample, system) = ((first_lane + l) / systems, (first_lane + l) % systems);
  // unused lanes of the last block repeat its last pair.
  for (int l = 0; l < L; ++l) {
    const int lane = first_lane + std::min(l, lanes - 1);
    const int sample = lane / systems_;
    const auto system = static_cast<std::size_t>(lane % systems_);
    for (int i = 0; i < n; ++i) {
      b.x[i].v[l] = initial_x_[system][2 * static_cast<std::size_t>(i)];
      b.y[i].v[l] = initial_x_[system][2 * static_cast<std::size_t>(i) + 1];
      b.vx[i].v[l] = b.vy[i].v[l] = 0.0F;
    }
    for (int i = 0; i + 2 < n; ++i)
      b.rest_curvature[i].v[l] = rest_curvature_[system][static_cast<std::size_t>(i)];
    for (int p = 0; p < parameters_; ++p) b.coefficients[p].v[l] = thetas(p, sample);
  }

  const float h = dt_;
  const float h_m = dt_ * inv_mass_;
  const float k = stiffness_;
  const float mu = friction_;
  const float d2 = smoothing2_;
  std::vector<char> grasped(static_cast<std::size_t>(n), 0);
  const int steps = schedule_.numTimeSteps();

  // Fold term of the current positions (uses the edges just computed).
  const auto accumulateFold = [&]() {
    for (int s = 0; s + 2 < n; ++s) {
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float c = (b.ex[s].v[l] * b.ex[s + 1].v[l] + b.ey[s].v[l] * b.ey[s + 1].v[l]) /
                        (b.len[s].v[l] * b.len[s + 1].v[l]);
        const float m = std::min(c, 0.0F);
        b.fold.v[l] -= m * m * m;
      }
    }
  };
  const auto computeEdges = [&]() {
    for (int e = 0; e + 1 < n; ++e) {
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float dx = b.x[e + 1].v[l] - b.x[e].v[l];
        const float dy = b.y[e + 1].v[l] - b.y[e].v[l];
        const float len2 = dx * dx + dy * dy;
        b.ex[e].v[l] = dx;
        b.ey[e].v[l] = dy;
        b.len[e].v[l] = std::sqrt(len2);
        b.inv_len2[e].v[l] = 1.0F / len2;
      }
    }
  };
  // Flush the float per-step sums into the double per-lane totals now and then, so float
  // rounding does not accumulate over thousands of steps.
  const double hd = schedule_.dt();
  const auto flush = [&]() {
    for (int l = 0; l < L; ++l) {
      b.cost[l][1] += static_cast<double>(b.velocity.v[l]) * hd * weights_.velocity;
      b.cost[l][2] += static_cast<double>(b.acceleration.v[l]) * (weights_.acceleration / hd);
      b.cost[l][3] += static_cast<double>(b.control.v[l]) * hd * weights_.control;
      b.cost[l][4] += static_cast<double>(b.fold.v[l]) * hd * weights_.fold;
      b.velocity.v[l] = b.acceleration.v[l] = b.control.v[l] = b.fold.v[l] = 0.0F;
    }
  };

  for (int t = 0; t < steps; ++t) {
    computeEdges();
    if (t > 0 && weights_.fold > 0.0) accumulateFold();

    // Forces: stretch, bending (through the turning angle, docs/model.md), friction.
    for (int i = 0; i < n; ++i) {
#pragma omp simd
      for (int l = 0; l < L; ++l) b.fx[i].v[l] = b.fy[i].v[l] = 0.0F;
    }
    for (int e = 0; e + 1 < n; ++e) {
      const float rest = rest_lengths_[static_cast<std::size_t>(e)];
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float tension = k * (b.len[e].v[l] - rest) / b.len[e].v[l];
        const float fx = tension * b.ex[e].v[l];
        const float fy = tension * b.ey[e].v[l];
        b.fx[e].v[l] += fx;
        b.fy[e].v[l] += fy;
        b.fx[e + 1].v[l] -= fx;
        b.fy[e + 1].v[l] -= fy;
      }
    }
    for (int i = 1; i + 1 < n; ++i) {
      const float w = bend_weights_[static_cast<std::size_t>(i - 1)];
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float ax = b.ex[i - 1].v[l], ay = b.ey[i - 1].v[l];
        const float bx = b.ex[i].v[l], by = b.ey[i].v[l];
        const float cross = ax * by - ay * bx;
        const float dot = ax * bx + ay * by;
        const float kappa = 2.0F * cross / (b.len[i - 1].v[l] * b.len[i].v[l] + dot);
        const float de_dphi =
            2.0F * w * (kappa - b.rest_curvature[i - 1].v[l]) * (1.0F + 0.25F * kappa * kappa);
        // q_a = J a / |a|² = −∂φ/∂a, q_b = J b / |b|² = ∂φ/∂b.
        const float qax = -ay * b.inv_len2[i - 1].v[l], qay = ax * b.inv_len2[i - 1].v[l];
        const float qbx = -by * b.inv_len2[i].v[l], qby = bx * b.inv_len2[i].v[l];
        b.fx[i - 1].v[l] -= de_dphi * qax;
        b.fy[i - 1].v[l] -= de_dphi * qay;
        b.fx[i].v[l] += de_dphi * (qax + qbx);
        b.fy[i].v[l] += de_dphi * (qay + qby);
        b.fx[i + 1].v[l] -= de_dphi * qbx;
        b.fy[i + 1].v[l] -= de_dphi * qby;
      }
    }

    // Grasps of this time step (the same for all lanes).
    const ControlSchedule::Instant instant = schedule_.at(t);
    const int grippers = instant.step < 0 ? 0 : schedule_.numGrippers(instant.step);
    std::fill(grasped.begin(), grasped.end(), 0);
    for (int g = 0; g < grippers; ++g) {
      const int p =
          schedule_.sequence()[static_cast<std::size_t>(instant.step)].points[static_cast<std::size_t>(g)];
      grasped[static_cast<std::size_t>(p)] = grasped[static_cast<std::size_t>(p) + 1] = 1;
    }

    // Free masses: friction, then symplectic Euler; velocity and acceleration terms.
    for (int i = 0; i < n; ++i) {
      if (grasped[static_cast<std::size_t>(i)]) continue;
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float vx = b.vx[i].v[l], vy = b.vy[i].v[l];
        const float friction = mu / std::sqrt(vx * vx + vy * vy + d2);
        const float nvx = vx + h_m * (b.fx[i].v[l] - friction * vx);
        const float nvy = vy + h_m * (b.fy[i].v[l] - friction * vy);
        b.acceleration.v[l] += (nvx - vx) * (nvx - vx) + (nvy - vy) * (nvy - vy);
        b.velocity.v[l] += nvx * nvx + nvy * nvy;
        b.vx[i].v[l] = nvx;
        b.vy[i].v[l] = nvy;
        b.x[i].v[l] += h * nvx;
        b.y[i].v[l] += h * nvy;
      }
    }

    // Grasped pairs: exact rigid motion by the twist of each lane's control.
    const float s = static_cast<float>(instant.s);
    for (int g = 0; g < grippers; ++g) {
      const int p =
          schedule_.sequence()[static_cast<std::size_t>(instant.step)].points[static_cast<std::size_t>(g)];
      const int q = p + 1;
      const Lanes* a[3];
      for (int c = 0; c < 3; ++c)
        a[c] = &b.coefficients[static_cast<std::size_t>(schedule_.offset(instant.step, g, c, instant.piece))];
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        float u[3];
        for (int c = 0; c < 3; ++c)
          u[c] = a[c][0].v[l] + s * (a[c][1].v[l] + s * (a[c][2].v[l] + s * a[c][3].v[l]));
        b.control.v[l] += u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        float cos_a = 0.0F, sin_a = 0.0F;
        smallRotation(h * u[2], cos_a, sin_a);
        const float cx = 0.5F * (b.x[p].v[l] + b.x[q].v[l]) + h * u[0];
        const float cy = 0.5F * (b.y[p].v[l] + b.y[q].v[l]) + h * u[1];
        const float rx = 0.5F * (b.x[p].v[l] - b.x[q].v[l]);
        const float ry = 0.5F * (b.y[p].v[l] - b.y[q].v[l]);
        const float hx = cos_a * rx - sin_a * ry;
        const float hy = sin_a * rx + cos_a * ry;
        const float px = cx + hx, py = cy + hy, qx = cx - hx, qy = cy - hy;
        const float pvx = (px - b.x[p].v[l]) / h, pvy = (py - b.y[p].v[l]) / h;
        const float qvx = (qx - b.x[q].v[l]) / h, qvy = (qy - b.y[q].v[l]) / h;
        b.acceleration.v[l] +=
            (pvx - b.vx[p].v[l]) * (pvx - b.vx[p].v[l]) + (pvy - b.vy[p].v[l]) * (pvy - b.vy[p].v[l]) +
            (qvx - b.vx[q].v[l]) * (qvx - b.vx[q].v[l]) + (qvy - b.vy[q].v[l]) * (qvy - b.vy[q].v[l]);
        b.velocity.v[l] += pvx * pvx + pvy * pvy + qvx * qvx + qvy * qvy;
        b.x[p].v[l] = px;
        b.y[p].v[l] = py;
        b.x[q].v[l] = qx;
        b.y[q].v[l] = qy;
        b.vx[p].v[l] = pvx;
        b.vy[p].v[l] = pvy;
        b.vx[q].v[l] = qvx;
        b.vy[q].v[l] = qvy;
      }
    }
    if ((t & 63) == 63) flush();
  }
  computeEdges();
  if (weights_.fold > 0.0) accumulateFold();
  flush();

  for (int l = 0; l < lanes; ++l) {
    double goal = 0.0;
    bool finite = true;
    for (int i = 0; i < n; ++i) {
      const double dx = static_cast<double>(b.x[i].v[l]) - target_[2 * static_cast<std::size_t>(i)];
      const double dy = static_cast<double>(b.y[i].v[l]) - target_[2 * static_cast<std::size_t>(i) + 1];
      goal += dx * dx + dy * dy;
      finite = finite && std::isfinite(b.x[i].v[l]) && std::isfinite(b.y[i].v[l]) &&
               std::isfinite(b.vx[i].v[l]) && std::isfinite(b.vy[i].v[l]);
    }
    const double total = weights_.goal * goal + b.cost[l][1] + b.cost[l][2] + b.cost[l][3] + b.cost[l][4];
    lane_costs[l] = (finite && std::isfinite(total)) ? total : std::numeric_limits<double>::infinity();
    if (positions != nullptr) {
      Eigen::Matrix2Xd x(2, n);
      for (int i = 0; i < n; ++i) {
        x(0, i) = static_cast<double>(b.x[i].v[l]) + origin_.x();
        x(1, i) = static_cast<double>(b.y[i].v[l]) + origin_.y();
      }
      (*positions)[static_cast<std::size_t>(first_lane + l)] = x;
    }
  }
}

void BatchRollout::evaluate(const Eigen::MatrixXf& thetas, Eigen::VectorXd& costs, int threads) const {
  DLOPLAN_ASSERT(thetas.rows() == parameters_, "θ samples do not fit the problem");
  const int samples = static_cast<int>(thetas.cols());
  const int lanes = samples * systems_;
  const int blocks = (lanes + L - 1) / L;
  std::vector<double> lane_costs(static_cast<std::size_t>(blocks) * L);
#pragma omp parallel for schedule(dynamic) num_threads(resolveThreads(threads))
  for (int blk = 0; blk < blocks; ++blk) {
    runBlock(thetas, blk * L, std::min(L, lanes - blk * L),
             lane_costs.data() + static_cast<std::ptrdiff_t>(blk) * L, nullptr);
  }
  costs.resize(samples);
  for (int k = 0; k < samples; ++k) {  // fixed order: independent of threads
    double sum = 0.0;
    for (int i = 0; i < systems_; ++i) sum += lane_costs[static_cast<std::size_t>(k * systems_ + i)];
    costs(k) = sum / systems_;
  }
}

void BatchRollout::finalPositions(const Eigen::MatrixXf& thetas,
                                  std::vector<Eigen::Matrix2Xd>& positions) const {
  const int lanes = static_cast<int>(thetas.cols()) * systems_;
  positions.assign(static_cast<std::size_t>(lanes), Eigen::Matrix2Xd());
  std::vector<double> lane_costs(L);
  for (int first = 0; first < lanes; first += L) {
    runBlock(thetas, first, std::min(L, lanes - first), lane_costs.data(), &positions);
  }
}

}  // namespace dloplan
