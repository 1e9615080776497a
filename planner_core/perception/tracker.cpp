#include "planner_core/perception/tracker.hpp"

#include "planner_core/perception/hungarian.hpp"

#include <algorithm>
#include <cmath>

namespace sf::perception {

const char* to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kTentative:
      return "tentative";
    case TrackStatus::kConfirmed:
      return "confirmed";
    case TrackStatus::kLost:
      return "lost";
  }
  return "?";
}

const char* to_string(MotionState s) {
  switch (s) {
    case MotionState::kUnknown:
      return "unknown";
    case MotionState::kMoving:
      return "moving";
    case MotionState::kStatic:
      return "static";
  }
  return "?";
}

geometry::Aabb Track::boxAt(double t_s, double margin_m) const {
  const Eigen::Vector2d c = positionAt(t_s);
  const double h = 0.5 * width_m + margin_m;
  return {Eigen::Vector3d(c.x() - h, c.y() - h, 0.0),
          Eigen::Vector3d(c.x() + h, c.y() + h, height_m + margin_m)};
}

Tracker::Tracker(const TrackerParams& params) : params_(params) {}

void Tracker::startTrack(const Object3D& o, double stamp_s) {
  Track t;
  t.id = next_id_++;
  t.kf = ConstantVelocityKF(params_.kf, o.centroid_world.head<2>());
  t.born_m = o.centroid_world.head<2>();
  t.class_id = o.class_id;
  t.created_s = t.last_update_s = stamp_s;
  t.hits = 1;
  t.structure_hits = o.through_structure ? 1 : 0;
  t.width_m = std::max(o.box_world.size().x(), o.box_world.size().y());
  t.height_m = o.box_world.max.z();
  tracks_.push_back(t);
}

void Tracker::fuse(Track& t, const Object3D& o, double stamp_s) {
  const Eigen::Vector2d z = o.centroid_world.head<2>();
  t.kf.predict(stamp_s - t.last_update_s);
  t.last_update_s = stamp_s;
  if (t.kf.mahalanobis2(z) > params_.reset_mahalanobis2) {
    // A tracking error (paper §3.2): forget the history and start again here.
    // A moving person found again far from where walking on would have put
    // them turned round or stopped unseen: the filter starts again, but they
    // stay a person known to be here, walking (confirmed, moving; a walker
    // who turned round at the end of their way and was tentative again was
    // passed over by the heading and walked into the vehicle: corridor,
    // seed 18). Anything else is tentative again.
    const bool walker = t.motion == MotionState::kMoving && t.status != TrackStatus::kTentative;
    t.kf = ConstantVelocityKF(params_.kf, z);
    t.born_m = z;
    t.travelled_m = 0.0;
    t.status = walker ? TrackStatus::kConfirmed : TrackStatus::kTentative;
    if (!walker) t.motion = MotionState::kUnknown;
    t.hits = walker ? params_.confirm_hits : 1;
    t.structure_hits = o.through_structure ? 1 : 0;
    t.above_vd = t.below_vd = 0;
    ++t.resets;
    return;
  }
  t.kf.update(z);
  ++t.hits;
  t.structure_hits += o.through_structure ? 1 : 0;
  t.travelled_m = std::max(t.travelled_m, (t.kf.position() - t.born_m).norm());
  const double speed_sigma = std::sqrt(std::max(t.kf.covariance()(2, 2), t.kf.covariance()(3, 3)));
  if (t.status == TrackStatus::kLost ||
      (t.status == TrackStatus::kTentative && t.hits >= params_.confirm_hits &&
       speed_sigma <= params_.confirm_speed_sigma_mps))
    t.status = TrackStatus::kConfirmed;
  const double a = params_.size_smoothing;
  t.width_m = (1 - a) * t.width_m + a * std::max(o.box_world.size().x(), o.box_world.size().y());
  t.height_m = (1 - a) * t.height_m + a * o.box_world.max.z();
  if (t.kf.velocity().norm() > params_.moving_speed_mps) {
    ++t.above_vd;
    t.below_vd = 0;
  } else {
    ++t.below_vd;
    t.above_vd = 0;
  }
  if (t.above_vd >= params_.motion_frames) t.motion = MotionState::kMoving;
  if (t.below_vd >= params_.motion_frames) t.motion = MotionState::kStatic;
}

void Tracker::update(std::span<const Object3D> objects, double stamp_s) {
  last_assignment_.assign(objects.size(), -1);
  // Cost: distance between each track's predicted position and each measurement.
  Eigen::MatrixXd cost(static_cast<Eigen::Index>(tracks_.size()),
                       static_cast<Eigen::Index>(objects.size()));
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const Eigen::Vector2d p = tracks_[i].positionAt(stamp_s);
    for (std::size_t j = 0; j < objects.size(); ++j)
      cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          (objects[j].centroid_world.head<2>() - p).norm();
  }
  const std::vector<int> match = solveGatedAssignment(cost, params_.gate_m);

  std::vector<bool> used(objects.size(), false);
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (match[i] < 0) continue;
    fuse(tracks_[i], objects[static_cast<std::size_t>(match[i])], stamp_s);
    used[static_cast<std::size_t>(match[i])] = true;
    last_assignment_[static_cast<std::size_t>(match[i])] = tracks_[i].id;
  }
  // Age unmatched tracks.
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (match[i] >= 0) continue;
    Track& t = tracks_[i];
    const double unseen = stamp_s - t.last_update_s;
    if (t.status == TrackStatus::kConfirmed && unseen > params_.lost_after_s)
      t.status = TrackStatus::kLost;
  }
  std::erase_if(tracks_, [&](const Track& t) {
    const double unseen = stamp_s - t.last_update_s;
    return (t.status == TrackStatus::kTentative && unseen > params_.tentative_timeout_s) ||
           (t.status == TrackStatus::kLost && unseen > params_.delete_after_s);
  });
  for (std::size_t j = 0; j < objects.size(); ++j) {
    if (used[j]) continue;
    startTrack(objects[j], stamp_s);
    last_assignment_[j] = tracks_.back().id;
  }
  noteSeenTogether();
  mergeDuplicates(stamp_s);
}

void Tracker::noteSeenTogether() {
  constexpr std::size_t kKept = 16;
  for (Track& t : tracks_) {
    if (std::find(last_assignment_.begin(), last_assignment_.end(), t.id) == last_assignment_.end())
      continue;
    for (const int other : last_assignment_) {
      if (other < 0 || other == t.id) continue;
      std::erase(t.seen_with, other);
      t.seen_with.push_back(other);
    }
    if (t.seen_with.size() > kKept)
      t.seen_with.erase(t.seen_with.begin(),
                        t.seen_with.end() - static_cast<std::ptrdiff_t>(kKept));
  }
}

void Tracker::mergeDuplicates(double stamp_s) {
  // A track measured now explains another near it, moving alike: the other is
  // the same person under an older or newer id. The one kept is the measured
  // one with more history; a lost track's history lives on in the found one.
  std::vector<int> drop;
  for (const Track& a : tracks_) {
    if (a.last_update_s != stamp_s) continue;
    for (const Track& b : tracks_) {
      if (a.id == b.id || std::find(drop.begin(), drop.end(), a.id) != drop.end()) continue;
      const bool b_live = b.last_update_s == stamp_s;
      if (b_live && b.hits > a.hits) continue;  // b is kept; a is dropped in b's turn
      if (b_live && b.hits == a.hits && b.id < a.id) continue;
      if (!b_live && std::find(a.seen_with.begin(), a.seen_with.end(), b.id) != a.seen_with.end())
        continue;  // once measured in the same frame: two people (a group walking abreast)
      const double near = b_live ? params_.duplicate_m : params_.duplicate_lost_m;
      if ((b.positionAt(stamp_s) - a.kf.position()).norm() >= near) continue;
      if ((b.kf.velocity() - a.kf.velocity()).norm() >= params_.duplicate_speed_mps &&
          b.hits >= params_.confirm_hits && a.hits >= params_.confirm_hits)
        continue;  // both velocities known and different: two people passing
      drop.push_back(b.id);
    }
  }
  std::erase_if(tracks_, [&](const Track& t) {
    return std::find(drop.begin(), drop.end(), t.id) != drop.end();
  });
  for (int& id : last_assignment_)
    if (std::find(drop.begin(), drop.end(), id) != drop.end()) id = -1;
}

}  // namespace sf::perception
