#pragma once
// The global static map: an OctoMap octree fed at a low rate, off the flight
// loop, by a worker thread. The flight loop only enqueues (a bounded queue that
// drops the oldest cloud when the worker falls behind), so OctoMap's insertion
// cost (tens of ms for a frame's cloud) never stalls perception. Moving
// objects' current boxes are cleared as in the local map.

#include "planner_core/geometry/box.hpp"

#include <Eigen/Core>

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <ostream>
#include <thread>
#include <vector>

namespace octomap {
class OcTree;
}

namespace sf::perception {

struct GlobalMapParams {
  double resolution_m = 0.1;
  double max_range_m = 6.0;
  std::size_t max_queued_clouds = 4;  ///< beyond this the oldest waiting cloud is dropped
  /// Called on the worker with the octree locked, before each cloud is inserted
  /// (tests use it to hold the worker busy; it stands for a slow insertion).
  std::function<void()> before_insert;
};

struct GlobalMapStats {
  std::size_t clouds_inserted = 0;
  std::size_t clouds_dropped = 0;
  std::size_t occupied_leaves = 0;
};

class GlobalMap {
 public:
  explicit GlobalMap(const GlobalMapParams& params = {});
  ~GlobalMap();  ///< finishes the queued work, then stops the worker
  GlobalMap(const GlobalMap&) = delete;
  GlobalMap& operator=(const GlobalMap&) = delete;

  /// Queues a cloud (world frame) seen from `sensor_origin`, and boxes to clear
  /// after inserting it. Returns at once.
  void enqueue(std::vector<Eigen::Vector3d> points, const Eigen::Vector3d& sensor_origin,
               std::vector<geometry::Aabb> clear_boxes);
  /// Blocks until the queue is empty and the worker idle.
  void flush();

  bool isOccupied(const Eigen::Vector3d& p) const;
  GlobalMapStats stats() const;
  /// Writes the octree in OctoMap's binary format (.bt, for octovis).
  bool writeBinary(std::ostream& out) const;

 private:
  struct Job {
    std::vector<Eigen::Vector3d> points;
    Eigen::Vector3d origin;
    std::vector<geometry::Aabb> clear;
  };
  void run();

  GlobalMapParams params_;
  std::unique_ptr<octomap::OcTree> tree_;
  // Two locks, so that enqueue() never waits for an insertion: mutex_ guards
  // the queue and the counters, tree_mutex_ the octree (held while inserting).
  mutable std::mutex mutex_;       ///< guards queue_, stats_ (counters), busy_, stop_
  mutable std::mutex tree_mutex_;  ///< guards tree_
  std::condition_variable wake_, idle_;
  std::deque<Job> queue_;
  GlobalMapStats stats_;
  bool busy_ = false;
  bool stop_ = false;
  std::thread worker_;
};

}  // namespace sf::perception
