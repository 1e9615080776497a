#include "planner_core/perception/global_map.hpp"

#include <gtest/gtest.h>

#include <sstream>

namespace sf::perception {
namespace {

TEST(GlobalMap, InsertsOffTheCallerThreadAndClearsPeople) {
  GlobalMap map;
  std::vector<Eigen::Vector3d> wall, person;
  for (double y = -1; y <= 1; y += 0.05)
    for (double z = 0.2; z <= 2; z += 0.05) wall.emplace_back(3.0, y, z);
  for (double z = 0.2; z <= 1.7; z += 0.05) person.emplace_back(1.5, 0.0, z);
  std::vector<Eigen::Vector3d> cloud = wall;
  cloud.insert(cloud.end(), person.begin(), person.end());
  map.enqueue(cloud, Eigen::Vector3d(0, 0, 1.2), {});
  map.flush();
  EXPECT_TRUE(map.isOccupied({3.0, 0.0, 1.0}));
  EXPECT_TRUE(map.isOccupied({1.5, 0.0, 1.0}));
  EXPECT_FALSE(map.isOccupied({2.0, 0.5, 1.0}));  // seen through
  // The person is known to be moving: cleared.
  map.enqueue({}, Eigen::Vector3d(0, 0, 1.2),
              {geometry::Aabb{Eigen::Vector3d(1.2, -0.3, 0), Eigen::Vector3d(1.8, 0.3, 1.9)}});
  map.flush();
  EXPECT_FALSE(map.isOccupied({1.5, 0.0, 1.0}));
  EXPECT_TRUE(map.isOccupied({3.0, 0.0, 1.0}));
  const GlobalMapStats s = map.stats();
  EXPECT_EQ(s.clouds_inserted, 2u);
  EXPECT_GT(s.occupied_leaves, 100u);
  std::ostringstream bt;
  ASSERT_TRUE(map.writeBinary(bt));
  EXPECT_EQ(bt.str().rfind("# Octomap OcTree binary file", 0), 0u);
}

TEST(GlobalMap, ABusyWorkerDropsTheOldestCloudsNotTheCaller) {
  GlobalMapParams p;
  p.max_queued_clouds = 2;
  GlobalMap map(p);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 20000; ++i) cloud.emplace_back(2.0 + 0.0001 * i, 0.0001 * i, 1.0);
  for (int k = 0; k < 20; ++k) map.enqueue(cloud, Eigen::Vector3d(0, 0, 1.0), {});
  map.flush();
  const GlobalMapStats s = map.stats();
  EXPECT_EQ(s.clouds_inserted + s.clouds_dropped, 20u);
  EXPECT_GT(s.clouds_inserted, 0u);
}

}  // namespace
}  // namespace sf::perception
