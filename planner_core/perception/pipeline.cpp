#include "planner_core/perception/pipeline.hpp"

#include <algorithm>
#include <chrono>

namespace sf::perception {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
}  // namespace

PerceptionPipeline::PerceptionPipeline(const PerceptionParams& params,
                                       std::unique_ptr<Detector> detector)
    : params_(params),
      detector_(std::move(detector)),
      tracker_(params.tracker),
      predictor_(params.prediction),
      local_map_(params.local_map) {
  if (params_.use_global_map) global_map_ = std::make_unique<GlobalMap>(params_.global_map);
}

std::vector<const Track*> PerceptionPipeline::movingTracks() const {
  std::vector<const Track*> out;
  for (const Track& t : tracker_.tracks())
    if (t.isMoving() && t.status != TrackStatus::kTentative) out.push_back(&t);
  return out;
}

bool PerceptionPipeline::structureAbove(const Object3D& o, const Eigen::Vector3d& camera) const {
  // Columns on the body's face toward the camera (its centre lies inside a
  // pillar taken for a person, where no ray reaches), from the box's top up:
  // a pillar goes on in most of them, a low ceiling starts higher, a person's
  // head has air above it.
  Eigen::Vector2d toward = camera.head<2>() - o.centroid_world.head<2>();
  if (toward.norm() < 1e-6) return false;
  toward.normalize();
  const double top = o.box_world.max.z();
  const double step = local_map_.params().resolution_m;
  for (const double s : {0.15, 0.25, 0.35}) {
    const Eigen::Vector2d q = o.centroid_world.head<2>() + s * toward;
    int occupied = 0;
    for (int k = 1; k <= 4; ++k) {
      const Eigen::Vector3d x(q.x(), q.y(), top + k * step);
      occupied += local_map_.isOccupied(x) &&
                  local_map_.occupiedFrames(x) >= params_.structure_above_frames;
    }
    if (occupied >= 3) return true;
  }
  return false;
}

bool PerceptionPipeline::sweeps(const Track& t) const {
  return t.isMoving() && t.travelled_m >= params_.swept_min_travel_m;
}

std::vector<const Track*> PerceptionPipeline::dynamicTracks(int min_hits) const {
  std::vector<const Track*> out;
  for (const Track& t : tracker_.tracks()) {
    if (t.hits < min_hits) continue;
    if (params_.standing_structure_in_map_only && t.mostlyThroughStructure() && !t.isMoving())
      continue;
    out.push_back(&t);
  }
  return out;
}

void PerceptionPipeline::process(const sensor::RgbdFrame& frame) {
  timings_ = {};
  last_stamp_s_ = frame.stamp_s;

  auto t0 = Clock::now();
  std::vector<Detection> dets = detector_->detect(frame);
  timings_.detect_ms = msSince(t0);

  // Keep this frame's depth and pose for detections that arrive late.
  sensor::RgbdFrame kept;
  kept.sequence = frame.sequence;
  kept.stamp_s = frame.stamp_s;
  kept.intrinsics = frame.intrinsics;
  kept.min_range_m = frame.min_range_m;
  kept.max_range_m = frame.max_range_m;
  kept.depth_mm = frame.depth_mm;
  kept.T_world_camera = frame.T_world_camera;
  history_.push_back(std::move(kept));
  while (history_.size() > static_cast<std::size_t>(std::max(1, params_.history_frames)))
    history_.pop_front();

  t0 = Clock::now();
  objects_.clear();
  auto frameOf = [&](std::int64_t seq) -> const sensor::RgbdFrame* {
    for (const auto& f : history_)
      if (f.sequence == seq) return &f;
    return nullptr;  // older than the history
  };
  // One detector call describes one frame; tracks are updated at its time.
  double measured_at = frame.stamp_s;
  if (!dets.empty())
    if (const sensor::RgbdFrame* f = frameOf(dets.front().frame_sequence)) measured_at = f->stamp_s;
  for (const Detection& d : dets) {
    if (d.score < params_.min_detection_score) continue;
    const sensor::RgbdFrame* f = frameOf(d.frame_sequence);
    if (!f) continue;
    if (auto o = liftDetection(d, *f, params_.lift)) {
      if (params_.structure_above_check && !o->through_structure)
        o->through_structure = structureAbove(*o, f->T_world_camera.translation());
      objects_.push_back(*o);
    }
  }
  timings_.lift_ms = msSince(t0);

  t0 = Clock::now();
  tracker_.update(objects_, measured_at);
  timings_.track_ms = msSince(t0);

  // What a moving track's body occupies now is left out of the static map,
  // and where its body is and was (since its first sighting) is cleared, except
  // space seen occupied over time. A track that has not moved (a person
  // standing, a pillar taken for one) claims nothing: the map keeps what the
  // camera sees, and the planner avoids the person through the prediction too.
  t0 = Clock::now();
  exclusions_.clear();
  cleared_.clear();
  if (params_.keep_people_out_of_map) {
    for (const Track& t : tracker_.tracks()) {
      if (!sweeps(t)) continue;
      const geometry::Aabb now = t.boxAt(frame.stamp_s, params_.exclusion_margin_m);
      exclusions_.push_back(now);
      cleared_.push_back(now);
      // Once, when it starts to count as moving: where its body stood and
      // walked before (from its first position to here), whose points went in.
      auto [it, fresh] = swept_since_.try_emplace(t.id, t.resets);
      if (!fresh && it->second == t.resets) continue;
      it->second = t.resets;
      const Eigen::Vector2d a = t.born_m, b = t.positionAt(frame.stamp_s);
      const int n = static_cast<int>((b - a).norm() / params_.trail_spacing_m) + 1;
      const double h = 0.5 * t.width_m + params_.exclusion_margin_m;
      for (int k = 0; k <= n; ++k) {
        const Eigen::Vector2d q = a + (b - a) * (static_cast<double>(k) / n);
        cleared_.push_back(
            {Eigen::Vector3d(q.x() - h, q.y() - h, 0.0),
             Eigen::Vector3d(q.x() + h, q.y() + h, t.height_m + params_.exclusion_margin_m)});
      }
    }
    std::erase_if(swept_since_, [&](const auto& kv) {
      return std::none_of(tracker_.tracks().begin(), tracker_.tracks().end(),
                          [&](const Track& t) { return t.id == kv.first; });
    });
  }
  local_map_.recenter(frame.T_world_camera.translation());
  local_map_.integrate(frame, exclusions_);
  local_map_.clear(cleared_, params_.keep_seen_frames);

  // A person is not seen through a wall: a track just measured with a wall
  // (seen occupied over time) on the line of sight before its body is a lift
  // gone wrong (depth from behind an edge, a box on the background).
  if (params_.drop_tracks_behind_walls && !objects_.empty()) {
    const Eigen::Vector3d cam = frame.T_world_camera.translation();
    std::vector<int> impossible;
    for (const Track& t : tracker_.tracks()) {
      if (t.last_update_s != measured_at) continue;
      const Eigen::Vector2d p = t.positionAt(frame.stamp_s);
      const Eigen::Vector2d d = p - cam.head<2>();
      const double reach = d.norm() - (0.5 * t.width_m + 0.3);
      const double z = std::clamp(cam.z(), 0.4, std::max(0.4, t.height_m - 0.3));
      const double step = 0.5 * local_map_.params().resolution_m;
      for (double s = 0.3; s < reach; s += step) {
        const Eigen::Vector2d q = cam.head<2>() + d * (s / d.norm());
        const Eigen::Vector3d x(q.x(), q.y(), z);
        if (local_map_.isOccupied(x) && local_map_.occupiedFrames(x) >= params_.keep_seen_frames) {
          impossible.push_back(t.id);
          break;
        }
      }
    }
    for (int id : impossible) tracker_.drop(id);
    dropped_tracks_ += static_cast<int>(impossible.size());
  }
  timings_.map_ms = msSince(t0);

  if (global_map_ && frames_ % std::max(1, params_.global_map_every_n_frames) == 0) {
    // Fed from the local grid: this frame's obstacle voxels that it is sure of.
    std::vector<Eigen::Vector3d> cloud;
    cloud.reserve(local_map_.lastHits().size());
    for (const auto& p : local_map_.lastHits())
      if (local_map_.logOdds(p) >= params_.global_map_min_logodds) cloud.push_back(p);
    global_map_->enqueue(std::move(cloud), frame.T_world_camera.translation(), cleared_);
  }
  ++frames_;
}

}  // namespace sf::perception
