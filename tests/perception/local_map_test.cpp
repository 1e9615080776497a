#include "planner_core/perception/local_map.hpp"

#include "planner_core/geometry/pose.hpp"
#include "planner_core/util/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::perception {
namespace {

// A frame whose every pixel sees a wall at distance d straight ahead (+x).
sensor::RgbdFrame wallFrame(double d, const Eigen::Vector3d& cam = Eigen::Vector3d(0, 0, 1.2)) {
  sensor::RgbdFrame f;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(160, 120, geometry::deg2rad(87), geometry::deg2rad(58));
  f.depth_mm = sensor::DepthImageMm(160, 120, 1, static_cast<std::uint16_t>(std::lround(d * 1000)));
  f.T_world_camera = geometry::forwardCameraPose(cam, 0.0);
  return f;
}

LocalMapParams smallMap() {
  LocalMapParams p;
  p.size_voxels = Eigen::Vector3i(64, 64, 32);
  p.pixel_stride = 1;
  return p;
}

TEST(LocalMap, WallIsOccupiedAndTheSpaceBeforeItFree) {
  LocalMap map(smallMap());
  map.recenter({0, 0, 1.2});
  for (int k = 0; k < 3; ++k) map.integrate(wallFrame(2.0), {});
  EXPECT_TRUE(map.isOccupied({2.05, 0.0, 1.2}));
  EXPECT_TRUE(map.isOccupied({2.05, 0.5, 1.0}));
  EXPECT_LT(map.logOdds({1.0, 0.0, 1.2}), 0.0f);  // seen through: free
  EXPECT_FALSE(map.isOccupied({1.0, 0.0, 1.2}));
  EXPECT_EQ(map.logOdds({2.6, 0.0, 1.2}), 0.0f);  // behind the wall: unknown
}

TEST(LocalMap, EveryVoxelInViewBeforeAWallIsSeen) {
  // The camera's full image, the flight's strides: every voxel wholly inside the
  // view and before the wall is reached by a ray (seen, and free), in every part
  // of the view. (A walk that stopped where an earlier ray had been left most of
  // the lower half unseen.)
  LocalMap map{LocalMapParams{}};
  const Eigen::Vector3d cam(0.03, -0.02, 1.27);
  const double yaw = 0.3, depth = 4.0;
  sensor::RgbdFrame f;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(640, 480, geometry::deg2rad(87), geometry::deg2rad(58));
  f.depth_mm = sensor::DepthImageMm(640, 480, 1, static_cast<std::uint16_t>(depth * 1000));
  f.T_world_camera = geometry::forwardCameraPose(cam, yaw);
  map.recenter(cam);
  map.integrate(f, {});
  const double tan_h = std::tan(geometry::deg2rad(87) / 2),
               tan_v = std::tan(geometry::deg2rad(58) / 2);
  const Eigen::Isometry3d camera_world = f.T_world_camera.inverse();
  int checked = 0, unseen = 0;
  for (double x = -4.95; x < 5; x += 0.1)
    for (double y = -4.95; y < 5; y += 0.1)
      for (double z = 0.05; z < 2.9; z += 0.1) {
        const Eigen::Vector3d q(x, y, z), c = camera_world * q;
        const double margin = 0.09 / std::max(c.z(), 1e-3);  // half a voxel's diagonal
        if (c.z() < 0.3 || c.z() > depth - 0.15 || std::abs(c.x()) / c.z() > tan_h - margin ||
            std::abs(c.y()) / c.z() > tan_v - margin)
          continue;
        ++checked;
        if (map.framesSinceSeen(q) != 0 || map.logOdds(q) >= 0.0f) ++unseen;
      }
  EXPECT_GT(checked, 5000);
  EXPECT_EQ(unseen, 0) << "of " << checked;
}

TEST(LocalMap, FreeSpaceEvidenceRemovesAnObstacleThatLeft) {
  LocalMap map(smallMap());
  map.recenter({0, 0, 1.2});
  for (int k = 0; k < 3; ++k) map.integrate(wallFrame(1.5), {});  // something at 1.5 m ...
  ASSERT_TRUE(map.isOccupied({1.55, 0.0, 1.2}));
  for (int k = 0; k < 6; ++k)
    map.integrate(wallFrame(3.0), {});  // ... is gone; the wall at 3 m shows
  EXPECT_FALSE(map.isOccupied({1.55, 0.0, 1.2}));
  EXPECT_TRUE(map.isOccupied({3.05, 0.0, 1.2}));
}

TEST(LocalMap, ExcludedBoxesAreNeverObstaclesAndClearingEmpties) {
  LocalMap map(smallMap());
  map.recenter({0, 0, 1.2});
  const geometry::Aabb person{Eigen::Vector3d(1.8, -0.4, 0), Eigen::Vector3d(2.3, 0.4, 1.9)};
  for (int k = 0; k < 5; ++k) map.integrate(wallFrame(2.0), std::span(&person, 1));
  EXPECT_FALSE(map.isOccupied({2.05, 0.0, 1.2}));  // inside the box: left out
  EXPECT_TRUE(map.isOccupied({2.05, 1.0, 1.2}));   // the rest of the wall is in
  map.clear(std::span(&person, 1));
  EXPECT_LT(map.logOdds({2.05, 0.0, 1.2}), 0.0f);
}

TEST(LocalMap, AClaimDoesNotEraseWhatWasSeenOccupiedOverTime) {
  const geometry::Aabb claim{Eigen::Vector3d(1.8, -0.4, 0), Eigen::Vector3d(2.3, 0.4, 1.9)};
  for (int seen : {5, 40}) {
    LocalMap map(smallMap());
    map.recenter({0, 0, 1.2});
    for (int k = 0; k < seen; ++k) map.integrate(wallFrame(2.0), {});
    EXPECT_EQ(map.occupiedFrames({2.05, 0.0, 1.2}), seen);
    map.clear(std::span(&claim, 1), 30);
    if (seen >= 30) {
      EXPECT_TRUE(map.isOccupied({2.05, 0.0, 1.2})) << "a wall seen for " << seen << " frames";
    } else {
      EXPECT_FALSE(map.isOccupied({2.05, 0.0, 1.2})) << "a body seen for " << seen << " frames";
    }
    map.clear(std::span(&claim, 1));  // without protection: cleared
    EXPECT_FALSE(map.isOccupied({2.05, 0.0, 1.2}));
    EXPECT_EQ(map.occupiedFrames({2.05, 0.0, 1.2}), 0);
  }
}

TEST(LocalMap, RingBufferKeepsWhatStaysAndForgetsWhatLeaves) {
  LocalMapParams p = smallMap();
  LocalMap map(p);
  map.recenter({0, 0, 1.2});
  for (int k = 0; k < 3; ++k) map.integrate(wallFrame(2.0), {});
  ASSERT_TRUE(map.isOccupied({2.05, 0.0, 1.2}));
  map.recenter({1.5, 0, 1.2});  // window (6.4 m wide) still holds x = 2
  EXPECT_TRUE(map.isOccupied({2.05, 0.0, 1.2}));
  map.recenter({8.0, 0, 1.2});  // now x = 2 is outside: gone, and its storage reused clean
  EXPECT_FALSE(map.inWindow(Eigen::Vector3d(2.05, 0.0, 1.2)));
  EXPECT_FALSE(map.isOccupied({2.05, 0.0, 1.2}));
  for (double x = map.windowMin().x() + 0.05; x < map.windowMax().x(); x += 0.1)
    EXPECT_EQ(map.logOdds({x, 0.0, 1.2}), 0.0f) << "stale voxel at x=" << x;
}

TEST(LocalMap, DistanceFieldMatchesBruteForce) {
  LocalMapParams p = smallMap();
  p.size_voxels = Eigen::Vector3i(32, 32, 16);
  p.distance_max_m = 1.0;
  p.distance_floor_m = -10;  // count every voxel
  LocalMap map(p);
  map.recenter({0, 0, 0.8});
  util::Rng rng(8);
  // Random obstacles: excluded-free integrate cannot place them, so use walls at random depths.
  std::vector<Eigen::Vector3d> occupied;
  for (int k = 0; k < 4; ++k) {
    const double d = rng.uniform(0.6, 1.4);
    const double yaw = rng.uniform(-3.1, 3.1);
    sensor::RgbdFrame f = wallFrame(d, Eigen::Vector3d(0, 0, 0.8));
    f.T_world_camera = geometry::forwardCameraPose(Eigen::Vector3d(0, 0, 0.8), yaw);
    f.depth_mm = sensor::DepthImageMm(160, 120, 1, 0);
    // A small patch only, so the field has structure.
    for (int v = 50; v < 70; ++v)
      for (int u = 70; u < 90; ++u)
        f.depth_mm.at(u, v) = static_cast<std::uint16_t>(std::lround(d * 1000));
    for (int j = 0; j < 3; ++j) map.integrate(f, {});
  }
  occupied = map.occupiedVoxels();
  ASSERT_GT(occupied.size(), 20u);
  // Every voxel centre (where the interpolated field equals the voxel's value)
  // whose interpolation stays inside the region: of the whole window and of a
  // region of it that is longer than it is wide.
  const Eigen::Vector3d lo = map.windowMin(), hi = map.windowMax();
  const geometry::Aabb part{lo + Eigen::Vector3d(0.4, 1.0, 0.0),
                            hi - Eigen::Vector3d(0.4, 1.0, 0.3)};
  for (const geometry::Aabb& region : {geometry::Aabb{lo, hi}, part}) {
    map.updateDistanceField(region);
    int checked = 0;
    for (double x = region.min.x() + 0.15; x < region.max.x() - 0.1; x += 0.1)
      for (double y = region.min.y() + 0.15; y < region.max.y() - 0.1; y += 0.1)
        for (double z = region.min.z() + 0.15; z < region.max.z() - 0.1; z += 0.1) {
          const Eigen::Vector3d q =
              ((Eigen::Vector3d(x, y, z) / 0.1).array().floor() + 0.5).matrix() * 0.1;
          double best = 1e9;
          for (const auto& o : occupied) best = std::min(best, (o - q).norm());
          ASSERT_NEAR(map.distance(q), std::min(best, p.distance_max_m), 1e-4) << q.transpose();
          ++checked;
        }
    EXPECT_GT(checked, 2000);
  }
}

TEST(LocalMap, DistanceGradientMatchesFiniteDifferences) {
  LocalMap map(smallMap());
  map.recenter({0, 0, 1.2});
  for (int k = 0; k < 3; ++k) map.integrate(wallFrame(1.5), {});
  map.updateDistanceField();
  util::Rng rng(2);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(rng.uniform(0.6, 1.3), rng.uniform(-0.5, 0.5), rng.uniform(0.9, 1.5));
    Eigen::Vector3d g;
    map.distance(p, &g);
    const double h = 1e-6;
    for (int a = 0; a < 3; ++a) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[a] = h;
      const double fd = (map.distance(p + e) - map.distance(p - e)) / (2 * h);
      EXPECT_NEAR(g[a], fd, 1e-5) << "axis " << a << " at " << p.transpose();
    }
  }
  // Toward the wall at x = 1.5 the distance falls.
  Eigen::Vector3d g;
  map.distance({1.0, 0, 1.2}, &g);
  EXPECT_LT(g.x(), -0.5);
}

TEST(LocalMap, RegionDistanceFieldAgreesWithTheFullOne) {
  LocalMap full(smallMap()), part(smallMap());
  for (LocalMap* m : {&full, &part}) {
    m->recenter({0, 0, 1.2});
    for (int k = 0; k < 3; ++k) m->integrate(wallFrame(1.7), {});
  }
  full.updateDistanceField();
  const geometry::Aabb region{Eigen::Vector3d(0.5, -1, 0.5), Eigen::Vector3d(1.4, 1, 2)};
  part.updateDistanceField(region);
  for (double x = 0.6; x < 1.35; x += 0.07)
    for (double y = -0.9; y < 0.9; y += 0.13)
      EXPECT_NEAR(part.distance({x, y, 1.2}), full.distance({x, y, 1.2}), 1e-5);
  EXPECT_DOUBLE_EQ(part.distance({-2.0, 0, 1.2}),
                   part.params().distance_max_m);  // outside the region
}

TEST(LocalMap, AFieldReusedForAPartOfItsRegionIsTheFieldOfThatPart) {
  // The escapes of one step ask for regions inside the plan's: the map has not
  // changed, so the field is reused, with the same values and the same
  // "outside" as a field computed for the part alone.
  LocalMap reused(smallMap()), fresh(smallMap());
  for (LocalMap* m : {&reused, &fresh}) {
    m->recenter({0, 0, 1.2});
    for (int k = 0; k < 3; ++k) m->integrate(wallFrame(1.7), {});
  }
  reused.updateDistanceField(
      geometry::Aabb{Eigen::Vector3d(-1, -2, 0.5), Eigen::Vector3d(2, 2, 2)});
  const geometry::Aabb part{Eigen::Vector3d(0.5, -1, 0.5), Eigen::Vector3d(1.4, 1, 2)};
  reused.updateDistanceField(part);
  fresh.updateDistanceField(part);
  for (double x = -1.5; x < 2.5; x += 0.07)
    for (double y = -1.9; y < 1.9; y += 0.13) {
      Eigen::Vector3d g1, g2;
      EXPECT_EQ(reused.distance({x, y, 1.2}, &g1), fresh.distance({x, y, 1.2}, &g2))
          << x << " " << y;
      EXPECT_EQ(g1, g2);
    }
}

TEST(LocalMap, AChangeToTheMapIsInTheNextField) {
  // Asked for the same region again after the map changed, the field is
  // computed anew: a wall cleared away, a wall seen, the window moved.
  LocalMap map(smallMap());
  map.recenter({0, 0, 1.2});
  for (int k = 0; k < 3; ++k) map.integrate(wallFrame(1.7), {});
  const geometry::Aabb region{Eigen::Vector3d(0.5, -1, 0.5), Eigen::Vector3d(1.9, 1, 2)};
  map.updateDistanceField(region);
  const Eigen::Vector3d before_wall(1.6, 0.0, 1.2);
  ASSERT_LT(map.distance(before_wall), 0.2);
  const geometry::Aabb wall{Eigen::Vector3d(1.6, -3, 0), Eigen::Vector3d(1.9, 3, 3)};
  map.clear(std::span(&wall, 1));
  map.updateDistanceField(region);
  EXPECT_GT(map.distance(before_wall), 0.9);
  for (int k = 0; k < 10; ++k) map.integrate(wallFrame(1.7), {});  // cleared to "free": more hits
  ASSERT_TRUE(map.isOccupied({1.75, 0.0, 1.2}));
  map.updateDistanceField(region);
  EXPECT_LT(map.distance(before_wall), 0.2);
  map.recenter({20, 0, 1.2});  // the wall leaves the window
  map.updateDistanceField(region);
  EXPECT_DOUBLE_EQ(map.distance(before_wall), map.params().distance_max_m);
}

}  // namespace
}  // namespace sf::perception
