#include "planner_core/perception/predictor.hpp"

#include "planner_core/geometry/convex_hull.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace sf::perception {
namespace {

Track walker() {
  Track t;
  KalmanParams p;
  Object3D o;
  t.kf = ConstantVelocityKF(p, Eigen::Vector2d(0, 0));
  for (int k = 1; k <= 60; ++k) {
    t.kf.predict(1.0 / 30);
    t.kf.update(Eigen::Vector2d(1.0 * k / 30, 0));
  }
  t.last_update_s = 2.0;
  t.width_m = 0.5;
  t.height_m = 1.75;
  t.motion = MotionState::kMoving;
  t.status = TrackStatus::kConfirmed;
  return t;
}

TEST(Predictor, ExtrapolatesTheVelocityWithGrowingUncertainty) {
  const Track t = walker();
  const Predictor pred;
  const auto path = pred.path(t, 2.0, 0.5, 6);
  ASSERT_EQ(path.size(), 6u);
  for (std::size_t k = 0; k < path.size(); ++k) {
    EXPECT_NEAR(path[k].position_m.x(), t.kf.position().x() + 0.5 * (k + 1) * t.kf.velocity().x(),
                1e-9);
    if (k > 0) {
      EXPECT_GT(path[k].sigma_m, path[k - 1].sigma_m);
      EXPECT_GT(pred.radius(t, path[k].t_s), pred.radius(t, path[k - 1].t_s));
    }
  }
}

TEST(Predictor, HullContainsThePersonThroughoutTheInterval) {
  const Track t = walker();
  const Predictor pred;
  const PredictedHull h = pred.hull(t, 2.5, 3.5);
  EXPECT_DOUBLE_EQ(h.z_min_m, 0.0);
  EXPECT_GT(h.z_max_m, 1.75);
  // Every disc of every intermediate time lies inside (radius is convex in time).
  for (double tt = 2.5; tt <= 3.5 + 1e-9; tt += 0.05) {
    const auto c = pred.at(t, tt).position_m;
    const double r = pred.radius(t, tt);
    for (int k = 0; k < 36; ++k) {
      const double a = 2 * std::numbers::pi * k / 36;
      EXPECT_TRUE(geometry::contains(h.footprint,
                                     c + 0.999 * r * Eigen::Vector2d(std::cos(a), std::sin(a))))
          << "t=" << tt;
    }
  }
  // And it is not absurdly large: no farther than the end discs' reach.
  const auto c0 = pred.at(t, 2.5).position_m, c1 = pred.at(t, 3.5).position_m;
  for (const auto& v : h.footprint) {
    const double reach =
        std::min((v - c0).norm() - pred.radius(t, 2.5), (v - c1).norm() - pred.radius(t, 3.5));
    EXPECT_LT(reach, 0.1 * pred.radius(t, 3.5));
  }
  EXPECT_EQ(h.vertices().size(), 2 * h.footprint.size());
}

TEST(ConvexHull, BruteForceContainment) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 50; ++i)
    pts.emplace_back(std::sin(i * 1.7) * (i % 7), std::cos(i * 2.3) * (i % 5));
  const auto hull = geometry::convexHull(pts);
  for (const auto& p : pts) EXPECT_TRUE(geometry::contains(hull, p));
  // Each hull edge has every point on its left (counter-clockwise order).
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const auto a = hull[i], b = hull[(i + 1) % hull.size()];
    for (const auto& p : pts)
      EXPECT_GE((b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()), -1e-12);
  }
}

}  // namespace
}  // namespace sf::perception
