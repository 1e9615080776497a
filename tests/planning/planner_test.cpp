#include "planner_core/planning/planner.hpp"

#include "planner_core/perception/predictor.hpp"
#include "planner_core/planning/segment_checks.hpp"
#include "planner_core/util/rng.hpp"
#include "tests/planning/fake_maps.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::planning {
namespace {

using testing::PillarMap;

PlanningProblem problem(const geometry::DistanceMap& map, Eigen::Vector3d start,
                        Eigen::Vector3d goal) {
  PlanningProblem pr;
  pr.start_control_points = geometry::UniformBspline::startControlPoints(
      start, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.25);
  pr.goal_m = goal;
  pr.map = &map;
  pr.bounds = {Eigen::Vector3d(-10, -10, 0), Eigen::Vector3d(20, 10, 3)};
  return pr;
}

// Independent check of a curve: dense samples against the map and the limits.
void expectSafeAndFeasible(const geometry::UniformBspline& b, const geometry::DistanceMap& map,
                           const VehicleLimits& lim, const Eigen::Vector3d& goal) {
  ASSERT_FALSE(b.empty());
  for (double t = b.startTime(); t <= b.endTime(); t += 0.01) {
    EXPECT_GE(map.distance(b.position(t)), lim.radius_m) << "t=" << t;
    EXPECT_LE(b.velocity(t).norm(), lim.max_speed_mps * 1.01) << "t=" << t;
    EXPECT_LE(b.acceleration(t).norm(), lim.max_accel_mps2 * std::sqrt(3.0) * 1.01) << "t=" << t;
  }
  EXPECT_NEAR((b.position(b.endTime()) - goal).norm(), 0.0, 1e-9);
  EXPECT_NEAR(b.velocity(b.endTime()).norm(), 0.0, 1e-9);
  for (const auto& v : b.velocityControlPoints()) EXPECT_LE(v.norm(), lim.max_speed_mps + 1e-3);
  for (const auto& a : b.accelerationControlPoints())
    EXPECT_LE(a.norm(), lim.max_accel_mps2 + 1e-3);
}

TEST(ControlPointSearch, StraightToTheGoalInFreeSpace) {
  const PillarMap map({});
  const VehicleLimits lim;
  const auto pr = problem(map, {0, 0, 1.2}, {5, 0, 1.2});
  const SearchResult r = searchControlPoints(pr, lim);
  ASSERT_EQ(r.status, SearchStatus::kReachedGoal);
  const geometry::UniformBspline b(r.control_points, 0.25, 0.0);
  expectSafeAndFeasible(b, map, lim, pr.goal_m);
  // Not much longer than the straight line, and near full speed in the middle.
  EXPECT_LT(b.duration(), 5.0 / lim.max_speed_mps + 3.0);
}

TEST(ControlPointSearch, GoesAroundAPillar) {
  const PillarMap map({{Eigen::Vector2d(3, 0), 0.5}});
  const VehicleLimits lim;
  const auto pr = problem(map, {0, 0, 1.2}, {6, 0, 1.2});
  const SearchResult r = searchControlPoints(pr, lim);
  ASSERT_EQ(r.status, SearchStatus::kReachedGoal) << r.expansions;
  expectSafeAndFeasible(geometry::UniformBspline(r.control_points, 0.25, 0.0), map, lim, pr.goal_m);
}

TEST(ControlPointSearch, AvoidsAPersonCrossingItsPath) {
  const PillarMap map({});
  const VehicleLimits lim;
  auto pr = problem(map, {0, 0, 1.2}, {8, 0, 1.2});
  // A walker crossing x = 4 from y = -4 toward +y at 1.2 m/s.
  perception::Track walker;
  walker.kf = perception::ConstantVelocityKF::withState(
      perception::ConstantVelocityKF(perception::KalmanParams{}, {4, -4}),
      Eigen::Vector4d(4, -4, 0, 1.2));
  walker.width_m = 0.5;
  walker.height_m = 1.75;
  perception::PredictionParams pp;
  pp.extra_margin_m += lim.radius_m + 0.1;
  const perception::Predictor predictor(pp);
  MovingObstacle o;
  for (int j = 0; j < 40; ++j)
    o.segment_hulls.push_back(predictor.hull(walker, j * 0.25, (j + 1) * 0.25));
  pr.obstacles.push_back(o);
  const PlanResult r = plan(pr, PlannerParams{});
  ASSERT_TRUE(r) << to_string(r.info.search_status);
  // Brute force: at every instant, the UAV keeps away from the walker's predicted centre.
  for (double t = 0; t <= r.trajectory.endTime(); t += 0.02) {
    const Eigen::Vector2d person = predictor.at(walker, t).position_m;
    EXPECT_GT((r.trajectory.position(t).head<2>() - person).norm(), 0.25 + lim.radius_m)
        << "t=" << t;
  }
  expectSafeAndFeasible(r.trajectory, map, lim, pr.goal_m);
}

// Two people walking abreast toward the UAV, 0.7 m apart (a 0.2 m gap between
// their bodies, the UAV 0.4 m wide), straddling its straight line: the plan
// goes around the pair, never between them.
TEST(ControlPointSearch, APairAbreastTooCloseToPassBetweenIsGoneAroundAsOne) {
  const PillarMap map({});
  const VehicleLimits lim;
  auto pr = problem(map, {0, 0, 1.2}, {10, 0, 1.2});
  perception::PredictionParams pp;
  pp.extra_margin_m += lim.radius_m + 0.1;
  const perception::Predictor predictor(pp);
  std::vector<perception::Track> pair(2);
  for (int k = 0; k < 2; ++k) {
    const double y = k == 0 ? 0.35 : -0.35;
    pair[k].kf = perception::ConstantVelocityKF::withState(
        perception::ConstantVelocityKF(perception::KalmanParams{}, {6, y}),
        Eigen::Vector4d(6, y, -1.0, 0));
    pair[k].width_m = 0.5;
    pair[k].height_m = 1.75;
    MovingObstacle o;
    for (int j = 0; j < 40; ++j)
      o.segment_hulls.push_back(predictor.hull(pair[k], j * 0.25, (j + 1) * 0.25));
    pr.obstacles.push_back(o);
  }
  const PlanResult r = plan(pr, PlannerParams{});
  ASSERT_TRUE(r) << to_string(r.info.search_status);
  bool met = false;
  for (double t = 0; t <= r.trajectory.endTime(); t += 0.02) {
    const Eigen::Vector3d uav = r.trajectory.position(t);
    for (const auto& person : pair) {
      const Eigen::Vector2d at = predictor.at(person, t).position_m;
      EXPECT_GT((uav.head<2>() - at).norm(), 0.25 + lim.radius_m) << "t=" << t;
    }
    // Where the UAV is level with the pair, it is outside both, on one side.
    if (std::abs(uav.x() - predictor.at(pair[0], t).position_m.x()) < 0.3) {
      met = true;
      EXPECT_GT(std::abs(uav.y()), 0.35 + 0.25 + lim.radius_m) << "t=" << t;
    }
  }
  EXPECT_TRUE(met);
  expectSafeAndFeasible(r.trajectory, map, lim, pr.goal_m);
}

TEST(ControlPointSearch, ReportsNoPathWhenWalledIn) {
  std::vector<PillarMap::Pillar> ring;
  for (int k = 0; k < 24; ++k)
    ring.push_back(
        {Eigen::Vector2d(6 + 1.2 * std::cos(k * M_PI / 12), 1.2 * std::sin(k * M_PI / 12)), 0.3});
  const PillarMap map(ring);
  SearchParams sp;
  sp.max_expansions = 3000;
  sp.max_time_s = 600.0;  // never the limit here: the expansion budget ends it, on any machine
  const SearchResult r =
      searchControlPoints(problem(map, {0, 0, 1.2}, {6, 0, 1.2}), VehicleLimits{}, sp);
  EXPECT_EQ(r.status, SearchStatus::kBudgetExhausted) << to_string(r.status);
  EXPECT_EQ(r.expansions, 3000);
  EXPECT_FALSE(static_cast<bool>(r));
}

// A start below the altitude band (a landing aborted at 0.16 m, still sinking
// at 0.4 m/s): the curve brakes the descent above the floor, climbs into the
// band and stays there; it never flies along below it. A goal down there (an
// escape at the vehicle's height) is not flown to at all. Checked on the
// dense curve, not on the search's own rules.
TEST(ControlPointSearch, AStartBelowTheAltitudeBandClimbsIntoItAndNeverFliesAlongTheFloor) {
  const PillarMap map({});
  const VehicleLimits lim;
  for (const double goal_z : {1.0, 0.5}) {
    PlanningProblem pr = problem(map, {0, 0, 0.16}, {3, 0, goal_z});
    pr.start_control_points = geometry::UniformBspline::startControlPoints(
        {0, 0, 0.16}, {0, 0, -0.4}, Eigen::Vector3d::Zero(), 0.25);
    const PlanResult r = plan(pr, PlannerParams{});
    ASSERT_TRUE(r.trajectory.duration() > 0.0) << goal_z << ": " << to_string(r.status);
    const geometry::UniformBspline& b = r.trajectory;
    bool in_band = false;
    double lowest = 9.0, along_low = 0.0;
    for (double t = b.startTime(); t <= b.endTime(); t += 0.01) {
      const Eigen::Vector3d p = b.position(t), v = b.velocity(t);
      lowest = std::min(lowest, p.z());
      if (p.z() >= lim.min_altitude_m) in_band = true;
      if (in_band) {
        EXPECT_GE(p.z(), lim.min_altitude_m - 0.02) << goal_z << " t=" << t;
      } else if (v.z() <= 0.0 && t > b.startTime() + 0.5) {
        along_low += 0.01;  // below the band and not on the way up once the descent is braked
      }
    }
    EXPECT_GE(lowest, 0.0) << goal_z;
    EXPECT_TRUE(in_band) << goal_z;
    EXPECT_LT(along_low, 0.05) << goal_z;
    EXPECT_NEAR((b.position(b.endTime()) - pr.goal_m).norm(), 0.0, 1e-9);
  }
  // The goal below the band: no curve.
  PlanningProblem low = problem(map, {0, 0, 0.16}, {1.5, 0, 0.16});
  low.start_control_points = geometry::UniformBspline::startControlPoints(
      {0, 0, 0.16}, {0, 0, -0.4}, Eigen::Vector3d::Zero(), 0.25);
  EXPECT_FALSE(static_cast<bool>(searchControlPoints(low, lim)));
}

// The evasion's last resort plans again with people's uncertainty capped
// small, but skips an escape whose first search no person's prism refused, or
// whose prisms are the same capped on every segment it checked: that search
// runs exactly the same. Checked on random scenes (pillars and walkers, some
// walled in, some walkers tracked long), against the search itself.
TEST(ControlPointSearch, ASearchSmallerPrismsCannotChangeRunsTheSame) {
  util::Rng rng(31);
  const VehicleLimits lim;
  SearchParams sp;
  sp.max_expansions = 600;
  sp.max_time_s = 600.0;  // the expansion budget ends it, on any machine
  int same = 0, failed_same = 0, refused = 0, refused_same_prisms = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<PillarMap::Pillar> pillars;
    const int n_pillars = static_cast<int>(rng.uniform(0, 8));
    for (int k = 0; k < n_pillars; ++k)
      pillars.push_back({Eigen::Vector2d(rng.uniform(1, 7), rng.uniform(-2, 2)), 0.3});
    if (trial % 4 == 0)  // walled in: a ring of pillars around the start
      for (int k = 0; k < 16; ++k)
        pillars.push_back(
            {Eigen::Vector2d(0.9 * std::cos(k * M_PI / 8), 0.9 * std::sin(k * M_PI / 8)), 0.25});
    const PillarMap map(pillars);
    auto pr = problem(map, {0, 0, 1.2}, {rng.uniform(4, 8), rng.uniform(-2, 2), 1.2});
    std::vector<perception::Track> walkers;
    for (int k = 0; k < 1 + trial % 3; ++k) {
      perception::Track w;
      const Eigen::Vector2d at(rng.uniform(-3, 9), rng.uniform(-4, 4));
      const double heading = rng.uniform(-M_PI, M_PI), speed = rng.uniform(0.3, 1.8);
      const Eigen::Vector2d v(speed * std::cos(heading), speed * std::sin(heading));
      perception::ConstantVelocityKF kf(perception::KalmanParams{}, at - 2.0 * v);
      if (trial % 2 == 0)  // tracked for 2 s: a small uncertainty, near prisms capped alike
        for (int f = 1; f <= 60; ++f) {
          kf.predict(1.0 / 30);
          kf.update(at - 2.0 * v + v * (f / 30.0));
        }
      w.kf = perception::ConstantVelocityKF::withState(
          kf, Eigen::Vector4d(at.x(), at.y(), v.x(), v.y()));
      w.width_m = 0.5;
      w.height_m = 1.75;
      walkers.push_back(w);
    }
    auto withPrisms = [&](double max_sigma_m) {
      perception::PredictionParams pp;
      pp.extra_margin_m += lim.radius_m + 0.1;
      pp.max_sigma_m = max_sigma_m;
      const perception::Predictor predictor(pp);
      PlanningProblem q = pr;
      for (const auto& w : walkers) {
        MovingObstacle o;
        for (int j = 0; j < 12; ++j)
          o.segment_hulls.push_back(predictor.hull(w, j * 0.25, (j + 1) * 0.25));
        q.obstacles.push_back(o);
      }
      return q;
    };
    const PlanningProblem full = withPrisms(0.5), tight = withPrisms(0.1);
    const SearchResult a = searchControlPoints(full, lim, sp);
    // Prisms refused segments: the same search only if the prisms are the same
    // on every segment it checked against people.
    auto samePrismsChecked = [&] {
      for (std::size_t o = 0; o < full.obstacles.size(); ++o)
        for (int j = 0; j <= a.deepest_people_check && j < 12; ++j) {
          const auto& x = full.obstacles[o].segment_hulls[static_cast<std::size_t>(j)];
          const auto& y = tight.obstacles[o].segment_hulls[static_cast<std::size_t>(j)];
          if (x.footprint != y.footprint || x.z_max_m != y.z_max_m) return false;
        }
      return true;
    };
    if (a.people_rejections > 0) {
      ++refused;
      if (!samePrismsChecked()) continue;
      ++refused_same_prisms;
    }
    const SearchResult b = searchControlPoints(tight, lim, sp);
    EXPECT_EQ(a.status, b.status) << "trial " << trial;
    EXPECT_EQ(a.expansions, b.expansions) << "trial " << trial;
    EXPECT_EQ(b.people_rejections, a.people_rejections) << "trial " << trial;
    ASSERT_EQ(a.control_points.size(), b.control_points.size()) << "trial " << trial;
    for (std::size_t i = 0; i < a.control_points.size(); ++i)
      EXPECT_EQ(a.control_points[i], b.control_points[i]) << "trial " << trial << " point " << i;
    ++same;
    if (!a) ++failed_same;
  }
  // Each kind happened: prisms that refused segments (some the same where
  // checked), and searches they did not touch, failed ones among them (the
  // cases the last resort skips).
  EXPECT_GE(refused, 40);
  EXPECT_GE(refused_same_prisms, 4);
  EXPECT_GE(same, 60);
  EXPECT_GE(failed_same, 20);
}
TEST(SegmentChecks, SeparatingPlaneSeparates) {
  perception::PredictedHull hull;
  hull.footprint = geometry::convexHull({{2, -0.5}, {3, -0.5}, {3, 0.5}, {2, 0.5}});
  hull.z_max_m = 1.8;
  const Eigen::Vector3d q[4] = {{0, 0, 1}, {0.5, 0.1, 1}, {1.0, 0.0, 1.1}, {1.5, -0.1, 1.2}};
  const auto plane = separateFromObstacle(q, hull);
  ASSERT_TRUE(plane.has_value());
  for (const auto& o : hull.vertices()) EXPECT_GE(plane->n.dot(o) + plane->d, 1.0 - 1e-9);
  for (const auto& p : q) EXPECT_LE(plane->n.dot(p) + plane->d, -1.0 + 1e-9);
  const Eigen::Vector3d overlapping[4] = {{1.5, 0, 1}, {2.2, 0, 1}, {2.6, 0, 1}, {3.5, 0, 1}};
  EXPECT_FALSE(separateFromObstacle(overlapping, hull).has_value());
  const Eigen::Vector3d above[4] = {{1.5, 0, 2.2}, {2.2, 0, 2.2}, {2.6, 0, 2.3}, {3.5, 0, 2.2}};
  const auto top = separateFromObstacle(above, hull);
  ASSERT_TRUE(top.has_value());
  for (const auto& o : hull.vertices()) EXPECT_GE(top->n.dot(o) + top->d, 1.0 - 1e-9);
  for (const auto& p : above) EXPECT_LE(top->n.dot(p) + top->d, -1.0 + 1e-9);
}

TEST(SegmentChecks, TheQuickSeparationTestAgreesWithTheSeparatingAxes) {
  // The search's shortcut (above the prism, bounding boxes apart) against the
  // full test, on random segments around random predicted footprints: near
  // misses, overlaps, touching boxes and segments above.
  util::Rng rng(11);
  int separated = 0, overlapping = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    perception::PredictedHull hull;
    const Eigen::Vector2d c(rng.uniform(-1, 1), rng.uniform(-1, 1));
    std::vector<Eigen::Vector2d> pts;
    for (int k = 0; k < 6; ++k)
      pts.push_back(c + Eigen::Vector2d(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)));
    hull.footprint = geometry::convexHull(std::move(pts));
    hull.z_max_m = 1.8;
    Eigen::Vector3d q[4];
    const Eigen::Vector3d start(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(1.0, 2.2));
    const Eigen::Vector3d step(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5),
                               rng.uniform(-0.1, 0.1));
    for (int i = 0; i < 4; ++i)
      q[i] =
          start + i * step + Eigen::Vector3d(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0);
    const bool full = separateFromObstacle(q, hull).has_value();
    ASSERT_EQ(segmentSeparated(q, hull), full) << "trial " << trial;
    ASSERT_EQ(segmentSeparated(q, PreparedHull(hull)), full) << "prepared, trial " << trial;
    (full ? separated : overlapping) += 1;
  }
  EXPECT_GT(separated, 2000);
  EXPECT_GT(overlapping, 800);
}

TEST(TrajectoryObjective, GradientsMatchFiniteDifferences) {
  const PillarMap map({{Eigen::Vector2d(3, 0.6), 0.4}});
  auto pr = problem(map, {0, 0, 1.2}, {6, 0, 1.2});
  perception::PredictedHull hull;
  hull.footprint = geometry::convexHull({{3.0, -2.0}, {3.6, -2.0}, {3.6, -1.4}, {3.0, -1.4}});
  hull.z_max_m = 1.9;
  MovingObstacle o;
  o.segment_hulls.assign(40, hull);
  pr.obstacles.push_back(o);
  const SearchResult s = searchControlPoints(pr, VehicleLimits{});
  ASSERT_TRUE(s);
  OptimizerParams op;
  op.pair_distance_m = 5.0;  // make sure planes are part of the problem
  const TrajectoryObjective f(pr, VehicleLimits{}, op, s.control_points, 0.25);
  ASSERT_GT(f.planes(), 0);
  util::Rng rng(4);
  std::vector<double> x = f.initialGuess();
  for (double& xi : x)
    xi += rng.normal(0, 0.05);  // off the search's curve, into the collision cost
  std::vector<double> g;
  f.cost(x, &g);
  const double h = 1e-6;
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (f.cost(xp, nullptr) - f.cost(xm, nullptr)) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-4 * (1 + std::abs(fd))) << "variable " << i;
  }
  std::vector<double> c, jac, cp, cm;
  f.evaluateConstraints(x, c, &jac);
  ASSERT_EQ(static_cast<int>(c.size()), f.constraints());
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    f.evaluateConstraints(xp, cp, nullptr);
    f.evaluateConstraints(xm, cm, nullptr);
    for (std::size_t k = 0; k < c.size(); ++k) {
      const double fd = (cp[k] - cm[k]) / (2 * h);
      ASSERT_NEAR(jac[k * x.size() + i], fd, 1e-4 * (1 + std::abs(fd)))
          << "constraint " << k << " variable " << i;
    }
  }
}

TEST(TrajectoryOptimizer, SmoothsTheSearchedCurveAndStaysFeasible) {
  const PillarMap map({{Eigen::Vector2d(3, 0), 0.5}});
  const VehicleLimits lim;
  const auto pr = problem(map, {0, 0, 1.2}, {6, 0.5, 1.2});
  const SearchResult s = searchControlPoints(pr, lim);
  ASSERT_TRUE(s);
  const OptimizeResult o = optimizeTrajectory(pr, lim, OptimizerParams{}, s.control_points, 0.25);
  EXPECT_TRUE(o.status == OptimizeStatus::kConverged || o.status == OptimizeStatus::kStoppedAtLimit)
      << to_string(o.status) << " " << o.nlopt_result;
  EXPECT_LT(o.cost_after, o.cost_before);
  EXPECT_LE(o.max_violation, 1e-2);
  expectSafeAndFeasible(geometry::UniformBspline(o.control_points, 0.25, 0.0), map, lim, pr.goal_m);
}

TEST(ControlPointSearch, ASlowSearchStepsAtItsOwnSpeed) {
  // Asked to fly slowly (a goto's speed), the search tries accelerations, an
  // altitude law and closed-set cells scaled with the speed
  // (SearchParams::speed_scale), and reaches any goal within searchReach.
  // Unscaled, it found no way at 0.3 m/s (every acceleration tried from rest
  // was too fast) and used its budget at 0.5 m/s on a goal 7 m away (a knot's
  // 0.125 m fell in the 0.2 m cell just expanded).
  const PillarMap map({});
  for (const double v : {1.0, 0.8, 0.5, 0.3, 0.2, 0.1}) {
    for (const double z0 : {1.2, 1.6}) {
      // (At 0.1 m/s the altitude law settles 0.4 m in more than the search's
      // 15 s; the autopilot's local goals change height in proportion to the
      // way they cover, a few centimetres at that speed.)
      if (v < 0.2 && z0 != 1.2) continue;
      VehicleLimits lim;
      lim.max_speed_mps = v;
      SearchParams sp;
      sp.speed_scale = v / VehicleLimits{}.max_speed_mps;
      const double d = std::min(7.0, searchReach(sp, lim));
      const auto pr = problem(map, {0, 0, z0}, {d, 0.3, 1.2});
      const SearchResult r = searchControlPoints(pr, lim, sp);
      ASSERT_EQ(r.status, SearchStatus::kReachedGoal)
          << v << " m/s from " << z0 << " m, " << d << " m";
      expectSafeAndFeasible(geometry::UniformBspline(r.control_points, 0.25, 0.0), map, lim,
                            pr.goal_m);
      EXPECT_LT(r.expansions, 200) << v << " m/s";
    }
  }
  VehicleLimits lim;
  for (const auto& [v, d] : {std::pair{0.5, 7.0}, std::pair{0.3, 3.0}}) {
    lim.max_speed_mps = v;
    EXPECT_NE(searchControlPoints(problem(map, {0, 0, 1.2}, {d, 0.3, 1.2}), lim).status,
              SearchStatus::kReachedGoal)
        << "unscaled at " << v << " m/s: the test no longer shows what scaling is for";
  }
  // At full speed nothing changes: the same curve with the scale at one.
  SearchParams one;
  one.speed_scale = 1.0;
  const auto pr = problem(map, {0, 0, 1.2}, {6, 0.5, 1.4});
  EXPECT_EQ(searchControlPoints(pr, VehicleLimits{}, one).control_points,
            searchControlPoints(pr, VehicleLimits{}).control_points);
}

}  // namespace
}  // namespace sf::planning
