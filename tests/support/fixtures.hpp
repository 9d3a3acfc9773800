#pragma once

// Rods and states for tests: random, near-straight and strongly bent configurations.

#include <Eigen/Core>
#include <random>

#include "dloplan/model/polyline.hpp"
#include "dloplan/model/rod.hpp"

namespace dloplan::test {

enum class Shape { kRandom, kNearlyStraight, kStronglyBent };

inline const char* shapeName(Shape s) {
  switch (s) {
    case Shape::kRandom:
      return "random";
    case Shape::kNearlyStraight:
      return "nearly_straight";
    case Shape::kStronglyBent:
      return "strongly_bent";
  }
  return "?";
}

// A polyline of n points whose turning angles follow `shape`, edge lengths near `h`
// (±10 % when `stretched`).
inline Eigen::Matrix2Xd makeShape(Shape shape, int n, double h, unsigned seed, bool stretched = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd angles(n - 1);
  Eigen::VectorXd lengths(n - 1);
  double angle = 3.0 * unit(rng);
  for (int e = 0; e < n - 1; ++e) {
    double turn = 0.0;
    switch (shape) {
      case Shape::kRandom:
        turn = 0.8 * unit(rng);
        break;
      case Shape::kNearlyStraight:
        turn = 1e-3 * unit(rng);
        break;
      case Shape::kStronglyBent:
        turn = (e % 2 == 0 ? 1.0 : -1.0) * (2.0 + 0.6 * std::abs(unit(rng)));
        break;
    }
    angle += e == 0 ? 0.0 : turn;
    angles(e) = angle;
    lengths(e) = h * (stretched ? 1.0 + 0.1 * unit(rng) : 1.0);
  }
  return polylineFromAngles(Eigen::Vector2d(0.1 * unit(rng), 0.1 * unit(rng)), angles, lengths);
}

// Velocities spanning |v| << d, ~ d and >> d.
inline Eigen::Matrix2Xd makeVelocities(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::Matrix2Xd v(2, n);
  for (int i = 0; i < n; ++i) {
    const double scale = (i % 3 == 0) ? 1e-3 : (i % 3 == 1 ? 0.1 : 2.0);
    v.col(i) = scale * Eigen::Vector2d(unit(rng), unit(rng));
  }
  return v;
}

// A rod with random rest lengths and rest curvature (not the state's), so every force term is
// away from its rest state.
inline Rod makeRod(const RodMaterial& material, int n, unsigned seed) {
  const Eigen::Matrix2Xd rest = makeShape(Shape::kRandom, n, 0.02, seed + 1000);
  return Rod::restingIn(material, rest);
}

}  // namespace dloplan::test
