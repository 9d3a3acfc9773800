// Body of the float32 rollout kernel; included by kernel_portable.cpp and kernel_avx512.cpp
// inside their namespaces. Same physics and objective as the double-precision reference,
// term by term (docs/model.md, docs/refine.md). Only builtins below: nothing with external
// linkage may differ between the two builds.

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // vector arguments of inlined helpers only

namespace {

constexpr int L = kLanes;                // stride of the lane arrays
constexpr int W = DLOPLAN_KERNEL_WIDTH;  // lanes per vector register (16 or 8), set by the including file
static_assert(L % W == 0);

// W lanes at once: GCC's vector extension, one register of the build's instruction set.
// Arithmetic on it is lane-wise IEEE, as in the double reference.
typedef float vf __attribute__((vector_size(4 * W)));

[[gnu::always_inline]] inline vf load(const float* p) {
  vf v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store(float* p, vf v) {
  __builtin_memcpy(p, &v, sizeof v);
}
[[gnu::always_inline]] inline vf splat(float a) {
  return vf{} + a;
}
[[gnu::always_inline]] inline vf vsqrt(vf a) {
  vf r;
  for (int k = 0; k < W; ++k) r[k] = __builtin_sqrtf(a[k]);
  return r;
}
[[gnu::always_inline]] inline vf vabs(vf a) {
  vf r;
  for (int k = 0; k < W; ++k) r[k] = __builtin_fabsf(a[k]);
  return r;
}

// sin and cos of the small per-step rotation Δt ω by Taylor series: exact in float for
// |Δt ω| < 0.3 (error < θ⁷/5040), i.e. |ω| < 300 rad/s at Δt = 1 ms.
[[gnu::always_inline]] inline void smallRotation(vf angle, vf& c, vf& s) {
  const vf a2 = angle * angle;
  c = 1.0F - a2 * (0.5F - a2 * (1.0F / 24.0F - a2 * (1.0F / 720.0F)));
  s = angle * (1.0F - a2 * (1.0F / 6.0F - a2 * (1.0F / 120.0F - a2 * (1.0F / 5040.0F))));
}

// Symplectic Euler for free mass j, with its velocity and acceleration terms.
[[gnu::always_inline]] inline void integrateFree(const Shared& k, const Lanes& b, vf mu, int j, vf fx, vf fy,
                                                 vf& velocity, vf& acceleration) {
  float* px = b.x + j * L;
  float* py = b.y + j * L;
  float* pvx = b.vx + j * L;
  float* pvy = b.vy + j * L;
  const vf vx = load(pvx);
  const vf vy = load(pvy);
  const vf friction = mu / vsqrt(vx * vx + vy * vy + k.smoothing2);
  const vf nvx = vx + k.h_m * (fx - friction * vx);
  const vf nvy = vy + k.h_m * (fy - friction * vy);
  acceleration += (nvx - vx) * (nvx - vx) + (nvy - vy) * (nvy - vy);
  velocity += nvx * nvx + nvy * nvy;
  store(pvx, nvx);
  store(pvy, nvy);
  store(px, load(px) + k.h * nvx);
  store(py, load(py) + k.h * nvy);
}

}  // namespace

// One pass over the masses per time step with a sliding window (two edges, three force
// accumulators) in registers: stretch of edge i, fold and bending at node i; then mass i − 1
// has all its forces and is integrated in place (later nodes no longer read it). Grasped
// masses are skipped and moved afterwards by their rigid motion from their old positions.
// kBendingDamping / kStretchDamping: the internal damping terms are compiled in only when the
// material has them, so a rope without damping runs the paper's model at its own cost.
template <bool kBendingDamping, bool kStretchDamping>
void simulateLanes(const Shared& k, const Lanes& b) {
  const int n = k.masses;
  const float h = k.h;
  const float inv_h = 1.0F / k.h;
  const vf mu = load(b.friction);
  vf velocity = {};
  vf acceleration = {};
  vf control = {};
  vf fold = {};
  // Float partial sums go into the double totals every 64 steps, so rounding does not build up.
  const auto flush = [&]() {
    for (int l = 0; l < W; ++l) {
      b.sums[0 * L + l] += static_cast<double>(velocity[l]);
      b.sums[1 * L + l] += static_cast<double>(acceleration[l]);
      b.sums[2 * L + l] += static_cast<double>(control[l]);
      b.sums[3 * L + l] += static_cast<double>(fold[l]);
    }
    velocity = acceleration = control = fold = vf{};
  };

  for (int t = 0; t <= k.steps; ++t) {
    const bool last = t == k.steps;  // then only the fold term of the final positions is left
    const StepInfo& step = k.schedule[last ? 0 : t];
    const bool with_fold = k.fold && t > 0;
    const int p0 = !last && step.grippers > 0 ? step.point[0] : -10;
    const int p1 = !last && step.grippers > 1 ? step.point[1] : -10;
    const auto free = [&](int j) {
      return !last && j != p0 && j != p0 + 1 && j != p1 && j != p1 + 1;
    };

    // Window: edge a = x_i − x_{i−1} (initial edge plus the change of the displacements);
    // forces f0 on mass i − 1, f1 on mass i.
    vf x1 = load(b.x + L);
    vf y1 = load(b.y + L);
    vf ax = load(b.edge_x) + (x1 - load(b.x));
    vf ay = load(b.edge_y) + (y1 - load(b.y));
    vf a_inv = 1.0F / vsqrt(ax * ax + ay * ay);
    vf a_len = (ax * ax + ay * ay) * a_inv;
    vf a_inv2 = a_inv * a_inv;
    vf tension = k.stiffness * (a_len - k.rest_lengths[0]) * a_inv;
    // For the damping terms only: the velocity of mass i, the relative velocity of edge a and
    // the rate of its direction angle, ω_a = (J a / |a|²) · Δv_a (φ̇ at node i is ω_b − ω_a).
    vf v1x = {}, v1y = {}, dvax = {}, dvay = {}, rate_a = {};
    if constexpr (kBendingDamping || kStretchDamping) {
      v1x = load(b.vx + L);
      v1y = load(b.vy + L);
      dvax = v1x - load(b.vx);
      dvay = v1y - load(b.vy);
    }
    if constexpr (kBendingDamping) rate_a = (ax * dvay - ay * dvax) * a_inv2;
    if constexpr (kStretchDamping) tension += k.stretch_damping * (dvax * ax + dvay * ay) * a_inv2;
    vf f0x = tension * ax;
    vf f0y = tension * ay;
    vf f1x = -f0x;
    vf f1y = -f0y;
    for (int i = 1; i + 1 < n; ++i) {
      const vf x2 = load(b.x + (i + 1) * L);
      const vf y2 = load(b.y + (i + 1) * L);
      const vf bx = load(b.edge_x + i * L) + (x2 - x1);
      const vf by = load(b.edge_y + i * L) + (y2 - y1);
      const vf b_len2 = bx * bx + by * by;
      const vf b_inv = 1.0F / vsqrt(b_len2);
      const vf b_len = b_len2 * b_inv;
      const vf b_inv2 = b_inv * b_inv;
      vf tb = k.stiffness * (b_len - k.rest_lengths[i]) * b_inv;
      vf v2x = {}, v2y = {}, dvbx = {}, dvby = {};
      if constexpr (kBendingDamping || kStretchDamping) {
        v2x = load(b.vx + (i + 1) * L);
        v2y = load(b.vy + (i + 1) * L);
        dvbx = v2x - v1x;
        dvby = v2y - v1y;
      }
      if constexpr (kStretchDamping) tb += k.stretch_damping * (dvbx * bx + dvby * by) * b_inv2;
      f1x += tb * bx;
      f1y += tb * by;
      vf f2x = -tb * bx;
      vf f2y = -tb * by;
      const vf cross = ax * by - ay * bx;
      const vf dot = ax * bx + ay * by;
      if (with_fold) {
        const vf c = dot * a_inv * b_inv;
        const vf m = 0.5F * (c - vabs(c));  // min(c, 0)
        fold -= m * m * m;
      }
      // Bending at node i: q_a = J a/|a|² = −∂φ/∂a, q_b = J b/|b|² = ∂φ/∂b.
      const vf kappa = 2.0F * cross / (a_len * b_len + dot);
      vf de_dphi = load(b.bend_weights + (i - 1) * L) * (kappa - load(b.rest_curvature + (i - 1) * L)) *
                   (1.0F + 0.25F * kappa * kappa);
      const vf qax = -ay * a_inv2;
      const vf qay = ax * a_inv2;
      const vf qbx = -by * b_inv2;
      const vf qby = bx * b_inv2;
      // Bending damping: −(2β/l̄) φ̇ ∇φ with φ̇ = ω_b − ω_a (ω_b = q_b · Δv_b), the same direction
      // as the bending force, so it adds to de/dφ.
      vf rate_b = {};
      if constexpr (kBendingDamping) {
        rate_b = qbx * dvbx + qby * dvby;
        de_dphi += k.damping_weights[i - 1] * (rate_b - rate_a);
      }
      f0x -= de_dphi * qax;
      f0y -= de_dphi * qay;
      f1x += de_dphi * (qax + qbx);
      f1y += de_dphi * (qay + qby);
      f2x -= de_dphi * qbx;
      f2y -= de_dphi * qby;
      if (free(i - 1)) integrateFree(k, b, mu, i - 1, f0x, f0y, velocity, acceleration);
      x1 = x2;
      y1 = y2;
      if constexpr (kBendingDamping || kStretchDamping) {
        v1x = v2x;
        v1y = v2y;
        dvax = dvbx;
        dvay = dvby;
        rate_a = rate_b;
      }
      ax = bx;
      ay = by;
      a_len = b_len;
      a_inv = b_inv;
      a_inv2 = b_inv2;
      f0x = f1x;
      f0y = f1y;
      f1x = f2x;
      f1y = f2y;
    }
    if (free(n - 2)) integrateFree(k, b, mu, n - 2, f0x, f0y, velocity, acceleration);
    if (free(n - 1)) integrateFree(k, b, mu, n - 1, f1x, f1y, velocity, acceleration);
    if (last) break;

    // Grasped pairs: exact rigid motion by each lane's twist, from their old positions.
    const float s = step.s;
    for (int g = 0; g < step.grippers; ++g) {
      const int p = step.point[g];
      const int q = p + 1;
      vf u[3];
      for (int c = 0; c < 3; ++c) {
        const float* a = b.coefficients + step.coefficient[g][c] * L;
        u[c] = load(a) + s * (load(a + L) + s * (load(a + 2 * L) + s * load(a + 3 * L)));
      }
      control += u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
      vf cos_a;
      vf sin_a;
      smallRotation(h * u[2], cos_a, sin_a);
      // In displacements: the midpoint moves by h u; the half-edge r = (x_p − x_q)/2 turns;
      // x_p = c + r, so u_p = (midpoint displacement) + e0/2 + r with e0 the initial edge p→q.
      const vf xp = load(b.x + p * L), yp = load(b.y + p * L), xq = load(b.x + q * L), yq = load(b.y + q * L);
      if (b.grasp_starts != nullptr && step.grasp >= 0) {
        // The pair as it is grasped, stored as loaded: computing the midpoint here would share
        // a product with the rigid motion below and change how it is contracted.
        float* start = b.grasp_starts + (step.grasp * kMaxStepGrippers + g) * 4 * L;
        store(start, xp);
        store(start + L, yp);
        store(start + 2 * L, xq);
        store(start + 3 * L, yq);
      }
      const vf half_ex = 0.5F * load(b.edge_x + p * L);
      const vf half_ey = 0.5F * load(b.edge_y + p * L);
      const vf cx = 0.5F * (xp + xq) + h * u[0] + half_ex;
      const vf cy = 0.5F * (yp + yq) + h * u[1] + half_ey;
      const vf rx = 0.5F * (xp - xq) - half_ex;
      const vf ry = 0.5F * (yp - yq) - half_ey;
      const vf hx = cos_a * rx - sin_a * ry;
      const vf hy = sin_a * rx + cos_a * ry;
      const vf npx = cx + hx, npy = cy + hy;
      const vf nqx = cx - hx - 2.0F * half_ex, nqy = cy - hy - 2.0F * half_ey;
      const vf pvx = (npx - xp) * inv_h, pvy = (npy - yp) * inv_h;
      const vf qvx = (nqx - xq) * inv_h, qvy = (nqy - yq) * inv_h;
      const vf dpx = pvx - load(b.vx + p * L), dpy = pvy - load(b.vy + p * L);
      const vf dqx = qvx - load(b.vx + q * L), dqy = qvy - load(b.vy + q * L);
      acceleration += dpx * dpx + dpy * dpy + dqx * dqx + dqy * dqy;
      velocity += pvx * pvx + pvy * pvy + qvx * qvx + qvy * qvy;
      store(b.x + p * L, npx);
      store(b.y + p * L, npy);
      store(b.x + q * L, nqx);
      store(b.y + q * L, nqy);
      store(b.vx + p * L, pvx);
      store(b.vy + p * L, pvy);
      store(b.vx + q * L, qvx);
      store(b.vy + q * L, qvy);
    }
    if ((t & 63) == 63) flush();
  }
  flush();
}

// The block's lanes, W at a time (they are independent).
void simulate(const Shared& k, const Lanes& b) {
  for (int offset = 0; offset < L; offset += W) {
    const Lanes part{b.x + offset,
                     b.y + offset,
                     b.vx + offset,
                     b.vy + offset,
                     b.edge_x + offset,
                     b.edge_y + offset,
                     b.rest_curvature + offset,
                     b.bend_weights + offset,
                     b.friction + offset,
                     b.coefficients + offset,
                     b.scratch,
                     b.sums + offset,
                     b.grasp_starts != nullptr ? b.grasp_starts + offset : nullptr};
    if (k.damping_weights != nullptr && k.stretch_damping != 0.0F) {
      simulateLanes<true, true>(k, part);
    } else if (k.damping_weights != nullptr) {
      simulateLanes<true, false>(k, part);
    } else if (k.stretch_damping != 0.0F) {
      simulateLanes<false, true>(k, part);
    } else {
      simulateLanes<false, false>(k, part);
    }
  }
}

#pragma GCC diagnostic pop
