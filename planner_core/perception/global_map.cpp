#include "planner_core/perception/global_map.hpp"

#include <octomap/OcTree.h>

namespace sf::perception {

GlobalMap::GlobalMap(const GlobalMapParams& params)
    : params_(params), tree_(std::make_unique<octomap::OcTree>(params.resolution_m)) {
  worker_ = std::thread([this] { run(); });
}

GlobalMap::~GlobalMap() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

void GlobalMap::enqueue(std::vector<Eigen::Vector3d> points, const Eigen::Vector3d& sensor_origin,
                        std::vector<geometry::Aabb> clear_boxes) {
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= params_.max_queued_clouds) {
      queue_.pop_front();
      ++stats_.clouds_dropped;
    }
    queue_.push_back({std::move(points), sensor_origin, std::move(clear_boxes)});
  }
  wake_.notify_one();
}

void GlobalMap::flush() {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [&] { return queue_.empty() && !busy_; });
}

void GlobalMap::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) {
      if (stop_) return;
      continue;
    }
    Job job = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();

    // Build the cloud outside the locks.
    octomap::Pointcloud cloud;
    cloud.reserve(job.points.size());
    for (const auto& p : job.points)
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                      static_cast<float>(p.z()));
    const octomap::point3d origin(static_cast<float>(job.origin.x()),
                                  static_cast<float>(job.origin.y()),
                                  static_cast<float>(job.origin.z()));
    {
      // The octree has its own lock: the flight loop's enqueue() never waits for this.
      std::lock_guard tree_lock(tree_mutex_);
      if (params_.before_insert) params_.before_insert();
      tree_->insertPointCloud(cloud, origin, params_.max_range_m, false, true);
      for (const auto& b : job.clear) {
        const double r = params_.resolution_m;
        for (double x = b.min.x() + 0.5 * r; x < b.max.x(); x += r)
          for (double y = b.min.y() + 0.5 * r; y < b.max.y(); y += r)
            for (double z = b.min.z() + 0.5 * r; z < b.max.z(); z += r)
              if (octomap::OcTreeNode* n = tree_->search(x, y, z); n && tree_->isNodeOccupied(n))
                tree_->setNodeValue(x, y, z, tree_->getClampingThresMinLog());
      }
    }
    lock.lock();
    ++stats_.clouds_inserted;
    busy_ = false;
    if (queue_.empty()) idle_.notify_all();
  }
}

bool GlobalMap::isOccupied(const Eigen::Vector3d& p) const {
  std::lock_guard lock(tree_mutex_);
  const octomap::OcTreeNode* n = tree_->search(p.x(), p.y(), p.z());
  return n && tree_->isNodeOccupied(n);
}

GlobalMapStats GlobalMap::stats() const {
  GlobalMapStats s;
  {
    std::lock_guard lock(mutex_);
    s = stats_;
  }
  std::lock_guard tree_lock(tree_mutex_);
  s.occupied_leaves = 0;
  for (auto it = tree_->begin_leafs(); it != tree_->end_leafs(); ++it)
    if (tree_->isNodeOccupied(*it)) ++s.occupied_leaves;
  return s;
}

bool GlobalMap::writeBinary(std::ostream& out) const {
  std::lock_guard lock(tree_mutex_);
  return tree_->writeBinaryConst(out);
}

}  // namespace sf::perception
