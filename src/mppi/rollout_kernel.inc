// Body of the float32 rollout kernel; included by kernel_portable.cpp and kernel_avx512.cpp
// inside their namespaces. Same physics and objective as the double-precision reference,
// term by term (docs/model.md, docs/refine.md). Only builtins below: nothing with external
// linkage may differ between the two builds.

namespace {

constexpr int L = kLanes;

inline float minf(float a, float b) { return a < b ? a : b; }

// sin and cos of the small per-step rotation Δt ω by Taylor series: exact in float for
// |Δt ω| < 0.3 (error < θ⁷/5040), i.e. |ω| < 300 rad/s at Δt = 1 ms, and it vectorizes.
inline void smallRotation(float angle, float& c, float& s) {
  const float a2 = angle * angle;
  c = 1.0F - a2 * (0.5F - a2 * (1.0F / 24.0F - a2 * (1.0F / 720.0F)));
  s = angle * (1.0F - a2 * (1.0F / 6.0F - a2 * (1.0F / 120.0F - a2 * (1.0F / 5040.0F))));
}

}  // namespace

void simulate(const Shared& k, const Lanes& b) {
  const int n = k.masses;
  float* __restrict fx = b.scratch;
  float* __restrict fy = fx + n * L;
  float* __restrict ex = fy + n * L;
  float* __restrict ey = ex + (n - 1) * L;
  float* __restrict len = ey + (n - 1) * L;
  float* __restrict inv_len2 = len + (n - 1) * L;
  float* __restrict x = b.x;
  float* __restrict y = b.y;
  float* __restrict vx = b.vx;
  float* __restrict vy = b.vy;
  const float* __restrict kappa_rest = b.rest_curvature;
  const float* __restrict coef = b.coefficients;

  alignas(64) float velocity[L] = {};
  alignas(64) float acceleration[L] = {};
  alignas(64) float control[L] = {};
  alignas(64) float fold[L] = {};
  const float h = k.h;
  const float inv_h = 1.0F / k.h;

  const auto edges = [&]() {
    for (int e = 0; e + 1 < n; ++e) {
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float dx = x[(e + 1) * L + l] - x[e * L + l];
        const float dy = y[(e + 1) * L + l] - y[e * L + l];
        const float len2 = dx * dx + dy * dy;
        const float inv_len = 1.0F / __builtin_sqrtf(len2);
        ex[e * L + l] = dx;
        ey[e * L + l] = dy;
        len[e * L + l] = len2 * inv_len;
        inv_len2[e * L + l] = inv_len * inv_len;
      }
    }
  };
  const auto foldTerm = [&]() {
    for (int s = 0; s + 2 < n; ++s) {
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float c = (ex[s * L + l] * ex[(s + 1) * L + l] + ey[s * L + l] * ey[(s + 1) * L + l]) /
                        (len[s * L + l] * len[(s + 1) * L + l]);
        const float m = minf(c, 0.0F);
        fold[l] -= m * m * m;
      }
    }
  };
  // Float partial sums go into the double totals every 64 steps, so rounding does not build up.
  const auto flush = [&]() {
    for (int l = 0; l < L; ++l) {
      b.sums[0 * L + l] += static_cast<double>(velocity[l]);
      b.sums[1 * L + l] += static_cast<double>(acceleration[l]);
      b.sums[2 * L + l] += static_cast<double>(control[l]);
      b.sums[3 * L + l] += static_cast<double>(fold[l]);
      velocity[l] = acceleration[l] = control[l] = fold[l] = 0.0F;
    }
  };

  for (int t = 0; t < k.steps; ++t) {
    const StepInfo& step = k.schedule[t];
    edges();
    if (t > 0 && k.fold) foldTerm();  // the running fold term of x^t, t >= 1

    // Stretch.
    for (int l = 0; l < L; ++l) fx[l] = fy[l] = 0.0F;
    for (int e = 0; e + 1 < n; ++e) {
      const float rest = k.rest_lengths[e];
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        // k (|e| − l) / |e|, with 1/|e| = |e| / |e|².
        const float tension = k.stiffness * (len[e * L + l] - rest) * len[e * L + l] * inv_len2[e * L + l];
        const float f_x = tension * ex[e * L + l];
        const float f_y = tension * ey[e * L + l];
        fx[e * L + l] += f_x;
        fy[e * L + l] += f_y;
        fx[(e + 1) * L + l] = -f_x;  // first force on mass e + 1: assign, no zeroing pass
        fy[(e + 1) * L + l] = -f_y;
      }
    }
    // Bending, through the turning angle: q_a = J a/|a|² = −∂φ/∂a, q_b = J b/|b|² = ∂φ/∂b.
    for (int i = 1; i + 1 < n; ++i) {
      const float w = k.bend_weights[i - 1];
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float ax = ex[(i - 1) * L + l], ay = ey[(i - 1) * L + l];
        const float bx = ex[i * L + l], by = ey[i * L + l];
        const float cross = ax * by - ay * bx;
        const float dot = ax * bx + ay * by;
        const float kappa = 2.0F * cross / (len[(i - 1) * L + l] * len[i * L + l] + dot);
        const float de_dphi = 2.0F * w * (kappa - kappa_rest[(i - 1) * L + l]) * (1.0F + 0.25F * kappa * kappa);
        const float qax = -ay * inv_len2[(i - 1) * L + l], qay = ax * inv_len2[(i - 1) * L + l];
        const float qbx = -by * inv_len2[i * L + l], qby = bx * inv_len2[i * L + l];
        fx[(i - 1) * L + l] -= de_dphi * qax;
        fy[(i - 1) * L + l] -= de_dphi * qay;
        fx[i * L + l] += de_dphi * (qax + qbx);
        fy[i * L + l] += de_dphi * (qay + qby);
        fx[(i + 1) * L + l] -= de_dphi * qbx;
        fy[(i + 1) * L + l] -= de_dphi * qby;
      }
    }

    // Free masses: friction, then symplectic Euler. Grasped ones are skipped here.
    const int p0 = step.grippers > 0 ? step.point[0] : -10;
    const int p1 = step.grippers > 1 ? step.point[1] : -10;
    for (int i = 0; i < n; ++i) {
      if (i == p0 || i == p0 + 1 || i == p1 || i == p1 + 1) continue;
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float v_x = vx[i * L + l], v_y = vy[i * L + l];
        const float friction = k.friction / __builtin_sqrtf(v_x * v_x + v_y * v_y + k.smoothing2);
        const float nvx = v_x + k.h_m * (fx[i * L + l] - friction * v_x);
        const float nvy = v_y + k.h_m * (fy[i * L + l] - friction * v_y);
        acceleration[l] += (nvx - v_x) * (nvx - v_x) + (nvy - v_y) * (nvy - v_y);
        velocity[l] += nvx * nvx + nvy * nvy;
        vx[i * L + l] = nvx;
        vy[i * L + l] = nvy;
        x[i * L + l] += h * nvx;
        y[i * L + l] += h * nvy;
      }
    }

    // Grasped pairs: exact rigid motion by each lane's twist.
    const float s = step.s;
    for (int g = 0; g < step.grippers; ++g) {
      const int p = step.point[g];
      const int q = p + 1;
      const float* a0 = coef + step.coefficient[g][0] * L;
      const float* a1 = coef + step.coefficient[g][1] * L;
      const float* a2 = coef + step.coefficient[g][2] * L;
#pragma omp simd
      for (int l = 0; l < L; ++l) {
        const float ux = a0[l] + s * (a0[L + l] + s * (a0[2 * L + l] + s * a0[3 * L + l]));
        const float uy = a1[l] + s * (a1[L + l] + s * (a1[2 * L + l] + s * a1[3 * L + l]));
        const float uw = a2[l] + s * (a2[L + l] + s * (a2[2 * L + l] + s * a2[3 * L + l]));
        control[l] += ux * ux + uy * uy + uw * uw;
        float cos_a = 0.0F;
        float sin_a = 0.0F;
        smallRotation(h * uw, cos_a, sin_a);
        const float xp = x[p * L + l], yp = y[p * L + l], xq = x[q * L + l], yq = y[q * L + l];
        const float cx = 0.5F * (xp + xq) + h * ux;
        const float cy = 0.5F * (yp + yq) + h * uy;
        const float rx = 0.5F * (xp - xq);
        const float ry = 0.5F * (yp - yq);
        const float hx = cos_a * rx - sin_a * ry;
        const float hy = sin_a * rx + cos_a * ry;
        const float npx = cx + hx, npy = cy + hy, nqx = cx - hx, nqy = cy - hy;
        const float pvx = (npx - xp) * inv_h, pvy = (npy - yp) * inv_h;
        const float qvx = (nqx - xq) * inv_h, qvy = (nqy - yq) * inv_h;
        const float dpx = pvx - vx[p * L + l], dpy = pvy - vy[p * L + l];
        const float dqx = qvx - vx[q * L + l], dqy = qvy - vy[q * L + l];
        acceleration[l] += dpx * dpx + dpy * dpy + dqx * dqx + dqy * dqy;
        velocity[l] += pvx * pvx + pvy * pvy + qvx * qvx + qvy * qvy;
        x[p * L + l] = npx;
        y[p * L + l] = npy;
        x[q * L + l] = nqx;
        y[q * L + l] = nqy;
        vx[p * L + l] = pvx;
        vy[p * L + l] = pvy;
        vx[q * L + l] = qvx;
        vy[q * L + l] = qvy;
      }
    }
    if ((t & 63) == 63) flush();
  }
  edges();
  if (k.fold) foldTerm();
  flush();
}
