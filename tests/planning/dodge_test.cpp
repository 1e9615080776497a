// The reflex of the last resort (planning/dodge.hpp): motion primitives scored
// by the clearance they keep to people's expected positions.

#include "planner_core/planning/dodge.hpp"

#include "tests/planning/fake_maps.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::planning {
namespace {

constexpr double kBody = 0.25;  // half a body's width

/// A person at `from` walking at `v`, sampled as the reflex samples them.
DodgePerson walker(const Eigen::Vector2d& from, const Eigen::Vector2d& v, double step_s,
                   const VehicleLimits& lim) {
  DodgePerson p;
  for (int k = 0; k <= 60; ++k) {
    p.at.push_back(from + v * (k * step_s));
    p.keep_m.push_back(kBody + lim.radius_m);
  }
  p.top_m = 1.8;
  return p;
}

DodgeProblem hovering(const geometry::DistanceMap& map) {
  DodgeProblem pr;
  pr.p = Eigen::Vector3d(0, 0, 1.2);
  pr.map = &map;
  pr.bounds = {Eigen::Vector3d(-10, -10, 0), Eigen::Vector3d(10, 10, 3)};
  return pr;
}

/// The least distance, by dense sampling, from the curve to the walker's body
/// (brute force, independent of dodgeClearance's sampling).
double leastGap(const geometry::UniformBspline& b, const DodgePerson& person, double step_s,
                double horizon_s, double radius) {
  double least = 1e9;
  for (double tau = 0.0; tau <= horizon_s; tau += 0.005) {
    const double k = std::min(tau / step_s, static_cast<double>(person.at.size() - 1));
    const auto i = static_cast<std::size_t>(std::floor(k));
    const std::size_t j = std::min(i + 1, person.at.size() - 1);
    const Eigen::Vector2d at = person.at[i] + (person.at[j] - person.at[i]) * (k - i);
    const Eigen::Vector3d q = b.position(b.startTime() + tau);
    if (q.z() > person.top_m + radius) continue;  // over their head
    least = std::min(least, (q.head<2>() - at).norm() - kBody - radius);
  }
  return least;
}

TEST(Dodge, ASideStepBeatsBrakingInTheWayOfAWalker) {
  const testing::PillarMap open({});
  const VehicleLimits lim;
  DodgeProblem pr = hovering(open);
  pr.people.push_back(walker({2.0, 0.0}, {-1.2, 0.0}, pr.step_s, lim));
  const Dodge d = bestDodge(pr, lim);
  ASSERT_FALSE(d.trajectory.empty());
  EXPECT_LT(d.brake_clearance_m, 0.0);  // staying put, the walker walks into it
  EXPECT_FALSE(d.braking);
  EXPECT_GT(d.clearance_m, 0.2);
  // The brute-force gap agrees with the score to within the sampling.
  const DodgeParams params;
  EXPECT_GT(leastGap(d.trajectory, pr.people[0], pr.step_s, params.horizon_s, lim.radius_m),
            d.clearance_m - 0.05);
  // Out of the walker's line (or over their head), not running ahead of them.
  const Eigen::Vector3d end = d.trajectory.position(d.trajectory.endTime());
  EXPECT_TRUE(std::abs(end.y()) > kBody + lim.radius_m || end.z() > 1.8 + lim.radius_m)
      << end.transpose();
  EXPECT_GT(end.x(), -1.0);
}

TEST(Dodge, NeverIntoAWall) {
  const testing::WallMap wall(0.7);  // a wall 0.7 m to the vehicle's left
  const VehicleLimits lim;
  DodgeProblem pr = hovering(wall);
  pr.people.push_back(walker({2.0, 0.0}, {-1.2, 0.0}, pr.step_s, lim));
  const Dodge d = bestDodge(pr, lim);
  ASSERT_FALSE(d.trajectory.empty());
  EXPECT_GT(d.clearance_m, 0.2);
  for (double t = d.trajectory.startTime(); t <= d.trajectory.endTime(); t += 0.01)
    EXPECT_GE(wall.distance(d.trajectory.position(t), nullptr), lim.radius_m) << "t=" << t;
  EXPECT_LT(d.trajectory.position(d.trajectory.endTime()).y(), 0.0);  // away from the wall
}

TEST(Dodge, TheGeofenceIsKeptLikeAWall) {
  // Walls often stand on the geofence (a corridor's sides), and the map may not
  // have seen them yet: the reflex keeps the fence by the same margin as a wall.
  const testing::PillarMap open({});
  VehicleLimits lim;
  lim.max_altitude_m = 1.4;  // no way over their head
  const DodgeParams params;
  DodgeProblem pr = hovering(open);
  pr.bounds.max.y() = 0.9;
  pr.p.y() = 0.3;
  const double keep = lim.radius_m + params.wall_margin_m;
  // At rest between the radius and the margin from the fence: refused, as it
  // would be next to a wall.
  DodgeProblem at_fence = pr;
  at_fence.p.y() = pr.bounds.max.y() - (lim.radius_m + keep) / 2;
  const auto rest = geometry::UniformBspline::startControlPoints(at_fence.p, {0, 0, 0}, {0, 0, 0},
                                                                 params.knot_interval_s);
  std::vector<Eigen::Vector3d> q(rest.begin(), rest.end());
  q.push_back(q.back());
  EXPECT_LE(dodgeClearance(geometry::UniformBspline(q, params.knot_interval_s, 0.0), at_fence, lim,
                           params),
            -1e8);
  // A walker head-on in a dead end (no way back, none on the other side, none
  // overhead): the way out runs toward the fence, wherever it stands, and never
  // nearer to it than a wall would be let.
  pr.bounds.min.y() = -0.5;
  pr.bounds.min.x() = -0.6;
  pr.people.push_back(walker({2.0, 0.0}, {-1.2, 0.0}, pr.step_s, lim));
  int toward_fence = 0;
  for (double fence = 0.8; fence <= 1.3; fence += 0.02) {
    pr.bounds.max.y() = fence;
    const Dodge d = bestDodge(pr, lim, params);
    ASSERT_FALSE(d.trajectory.empty());
    double most = -1e9;
    for (double t = d.trajectory.startTime(); t <= d.trajectory.endTime(); t += 0.01)
      most = std::max(most, d.trajectory.position(t).y());
    EXPECT_LE(most, fence - keep + 0.01) << "fence at y = " << fence;
    if (most > pr.p.y() + 0.2) ++toward_fence;
  }
  EXPECT_GT(toward_fence, 10);
}

TEST(Dodge, NobodyComingBrakingIsTheChoice) {
  const testing::PillarMap open({});
  const VehicleLimits lim;
  DodgeProblem pr = hovering(open);
  pr.people.push_back(walker({2.0, 0.0}, {1.2, 0.0}, pr.step_s, lim));  // walking away
  const Dodge d = bestDodge(pr, lim);
  EXPECT_TRUE(d.braking);
  EXPECT_NEAR(d.clearance_m, d.brake_clearance_m, 1e-9);
}

TEST(Dodge, APrimitiveFromFullSpeedKeepsTheLimitsAndEndsAtRest) {
  const testing::PillarMap open({});
  const VehicleLimits lim;
  DodgeProblem pr = hovering(open);
  pr.v = Eigen::Vector3d(1.4, 0.0, 0.0);  // flying at a walker coming head-on
  pr.people.push_back(walker({3.0, 0.1}, {-1.2, 0.0}, pr.step_s, lim));
  const Dodge d = bestDodge(pr, lim);
  ASSERT_FALSE(d.trajectory.empty());
  EXPECT_FALSE(d.braking);
  EXPECT_GT(d.clearance_m, d.brake_clearance_m + 0.1);
  const auto& b = d.trajectory;
  EXPECT_NEAR((b.velocity(b.startTime()) - pr.v).norm(), 0.0, 1e-9);
  for (const auto& v : b.velocityControlPoints()) EXPECT_LE(v.norm(), lim.max_speed_mps + 1e-9);
  const auto acc = b.accelerationControlPoints();
  for (std::size_t i = 1; i < acc.size(); ++i)  // the first is the start state's
    EXPECT_LE(acc[i].norm(), lim.max_accel_mps2 + 1e-9) << i;
  EXPECT_NEAR(b.velocity(b.endTime()).norm(), 0.0, 1e-9);
  for (double t = b.startTime(); t <= b.endTime(); t += 0.02) {
    EXPECT_GE(b.position(t).z(), lim.min_altitude_m - 1e-6);
    EXPECT_LE(b.position(t).z(), lim.max_altitude_m + 1e-6);
  }
}

}  // namespace
}  // namespace sf::planning
