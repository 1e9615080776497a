#include "planner_core/geometry/bspline.hpp"

#include "planner_core/util/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::geometry {
namespace {

// Independent answer: Cox-de Boor recursion on the uniform knot vector
// t_k = t0 + (k - 3) dt, k = 0..n+3 (degree 3).
double coxDeBoor(int i, int p, double t, double t0, double dt) {
  const auto knot = [&](int k) { return t0 + (k - 3) * dt; };
  if (p == 0) return (t >= knot(i) && t < knot(i + 1)) ? 1.0 : 0.0;
  const double a = (t - knot(i)) / (knot(i + p) - knot(i));
  const double b = (knot(i + p + 1) - t) / (knot(i + p + 1) - knot(i + 1));
  return a * coxDeBoor(i, p - 1, t, t0, dt) + b * coxDeBoor(i + 1, p - 1, t, t0, dt);
}

std::vector<Eigen::Vector3d> randomPoints(int n, std::uint64_t seed) {
  util::Rng rng(seed);
  std::vector<Eigen::Vector3d> q;
  for (int i = 0; i < n; ++i)
    q.emplace_back(rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0, 2));
  return q;
}

TEST(UniformBspline, MatchesCoxDeBoor) {
  const auto q = randomPoints(9, 1);
  const UniformBspline b(q, 0.3, 2.0);
  EXPECT_NEAR(b.duration(), 6 * 0.3, 1e-12);
  for (double t = 2.0; t < b.endTime(); t += 0.0137) {
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();
    for (int i = 0; i < 9; ++i)
      ref += coxDeBoor(i, 3, t, 2.0 - 0.0 * 0.3, 0.3) * q[static_cast<std::size_t>(i)];
    EXPECT_NEAR((b.position(t) - ref).norm(), 0.0, 1e-9) << "t=" << t;
  }
}

TEST(UniformBspline, DerivativesMatchFiniteDifferences) {
  const UniformBspline b(randomPoints(10, 2), 0.25, 0.0);
  const double h = 1e-5;
  for (double t = 0.01; t < b.endTime() - 0.01; t += 0.071) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d fd = (b.evaluate(t + h, k) - b.evaluate(t - h, k)) / (2 * h);
      EXPECT_NEAR((b.evaluate(t, k + 1) - fd).norm(), 0.0, 1e-4 * (1 + fd.norm()))
          << "t=" << t << " k=" << k;
    }
  }
}

TEST(UniformBspline, StartControlPointsGiveTheStartState) {
  const Eigen::Vector3d p(1, 2, 1.2), v(0.7, -0.3, 0.1), a(-1.0, 2.0, 0.5);
  const auto s = UniformBspline::startControlPoints(p, v, a, 0.25);
  std::vector<Eigen::Vector3d> q(s.begin(), s.end());
  q.push_back(Eigen::Vector3d(3, 3, 1));
  const UniformBspline b(q, 0.25, 5.0);
  EXPECT_NEAR((b.position(5.0) - p).norm(), 0.0, 1e-12);
  EXPECT_NEAR((b.velocity(5.0) - v).norm(), 0.0, 1e-12);
  EXPECT_NEAR((b.acceleration(5.0) - a).norm(), 0.0, 1e-12);
}

TEST(UniformBspline, ConvexHullBoundsPositionVelocityAcceleration) {
  const auto q = randomPoints(12, 3);
  const UniformBspline b(q, 0.2, 0.0);
  const double vmax = b.maxVelocityComponent(), amax = b.maxAccelerationComponent();
  for (double t = 0; t <= b.endTime(); t += 0.003) {
    const int i = b.segmentAt(t);
    Eigen::Vector3d lo = q[static_cast<std::size_t>(i)], hi = lo;
    for (int k = 1; k < 4; ++k) {
      lo = lo.cwiseMin(q[static_cast<std::size_t>(i + k)]);
      hi = hi.cwiseMax(q[static_cast<std::size_t>(i + k)]);
    }
    const Eigen::Vector3d p = b.position(t);
    EXPECT_TRUE(((p - lo).array() >= -1e-9).all() && ((hi - p).array() >= -1e-9).all()) << t;
    EXPECT_LE(b.velocity(t).cwiseAbs().maxCoeff(), vmax + 1e-9);
    EXPECT_LE(b.acceleration(t).cwiseAbs().maxCoeff(), amax + 1e-9);
  }
}

TEST(UniformBspline, RejectsBadInput) {
  EXPECT_THROW(UniformBspline(randomPoints(3, 1), 0.2, 0), std::invalid_argument);
  EXPECT_THROW(UniformBspline(randomPoints(5, 1), 0.0, 0), std::invalid_argument);
  EXPECT_TRUE(UniformBspline().empty());
}

}  // namespace
}  // namespace sf::geometry
