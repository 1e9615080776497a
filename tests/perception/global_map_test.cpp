#include "planner_core/perception/global_map.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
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
  // The worker is held inside its first insertion (the octree locked) until the
  // test lets it go; meanwhile the caller queues five more clouds.
  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  bool first = true;
  GlobalMapParams p;
  p.max_queued_clouds = 2;
  p.before_insert = [&] {
    if (!first) return;
    first = false;
    entered.set_value();
    released.wait();
  };
  GlobalMap map(p);
  // Cloud k: a patch of points at (3, -2 + 0.8 k, 1), each in its own direction.
  auto cloud = [](int k) {
    std::vector<Eigen::Vector3d> c;
    for (double dy = -0.1; dy <= 0.1; dy += 0.05)
      for (double dz = -0.1; dz <= 0.1; dz += 0.05)
        c.emplace_back(3.0, -2.0 + 0.8 * k + dy, 1.0 + dz);
    return c;
  };
  const Eigen::Vector3d origin(0, 0, 1);
  map.enqueue(cloud(0), origin, {});
  entered.get_future().wait();  // the worker is busy with cloud 0
  // Every enqueue returns while the worker holds the octree (were it to wait for
  // the worker, this would never finish: the worker waits for the test).
  auto caller = std::async(std::launch::async, [&] {
    for (int k = 1; k <= 5; ++k) map.enqueue(cloud(k), origin, {});
  });
  ASSERT_EQ(caller.wait_for(std::chrono::seconds(60)), std::future_status::ready)
      << "enqueue() waited for the busy worker";
  release.set_value();
  map.flush();
  const GlobalMapStats s = map.stats();
  EXPECT_EQ(s.clouds_dropped, 3u);   // 1, 2, 3: the oldest waiting
  EXPECT_EQ(s.clouds_inserted, 3u);  // 0, then the two newest
  EXPECT_EQ(s.clouds_inserted + s.clouds_dropped, 6u);
  for (int k = 0; k <= 5; ++k) {
    const bool kept = k == 0 || k >= 4;
    EXPECT_EQ(map.isOccupied({3.0, -2.0 + 0.8 * k, 1.0}), kept) << "cloud " << k;
  }
}

}  // namespace
}  // namespace sf::perception
