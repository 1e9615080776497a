#include "sim/pedestrian.hpp"

#include <algorithm>
#include <cmath>

namespace sf::sim {

PedestrianPath::PedestrianPath(const PersonSpec& spec, const BodyParams& body)
    : spec_(spec), body_(body), points_(spec.waypoints_m) {
  // Unroll one cycle into a single polyline: out and back, or around and closed.
  if (spec.mode == PathMode::kBackAndForth) {
    for (auto it = spec.waypoints_m.rbegin() + 1; it != spec.waypoints_m.rend(); ++it)
      points_.push_back(*it);
  } else {
    points_.push_back(spec.waypoints_m.front());
  }
  cumulative_m_.assign(points_.size(), 0.0);
  for (std::size_t i = 1; i < points_.size(); ++i)
    cumulative_m_[i] = cumulative_m_[i - 1] + (points_[i] - points_[i - 1]).norm();
  cycle_m_ = cumulative_m_.back();
}

double PedestrianPath::cycleTime() const {
  if (spec_.speed_mps <= 0.0) return 0.0;
  const double pauses = spec_.mode == PathMode::kBackAndForth ? 2.0 : 1.0;
  return cycle_m_ / spec_.speed_mps + pauses * spec_.pause_s;
}

double PedestrianPath::arcLengthAt(double t_s, bool* standing) const {
  *standing = false;
  if (spec_.pause_s <= 0.0 || spec_.speed_mps <= 0.0) {
    double s = std::fmod(spec_.phase * cycle_m_ + spec_.speed_mps * t_s, cycle_m_);
    return s < 0.0 ? s + cycle_m_ : s;
  }
  // One cycle in time: walk to the far turn, stand, walk back (or around), stand.
  const double far_m = spec_.mode == PathMode::kBackAndForth
                           ? cumulative_m_[spec_.waypoints_m.size() - 1]
                           : cycle_m_;
  const double walk_out_s = far_m / spec_.speed_mps;
  const double walk_back_s = (cycle_m_ - far_m) / spec_.speed_mps;
  const double pauses = spec_.mode == PathMode::kBackAndForth ? 2.0 : 1.0;
  const double cycle_s = walk_out_s + walk_back_s + pauses * spec_.pause_s;
  double tau = std::fmod(spec_.phase * cycle_s + t_s, cycle_s);
  if (tau < 0.0) tau += cycle_s;
  if (tau < walk_out_s) return tau * spec_.speed_mps;
  tau -= walk_out_s;
  if (spec_.mode == PathMode::kBackAndForth) {
    if (tau < spec_.pause_s) {
      *standing = true;
      return far_m;
    }
    tau -= spec_.pause_s;
    if (tau < walk_back_s) return far_m + tau * spec_.speed_mps;
  }
  *standing = true;  // at the start of the cycle, the last instant of its polyline
  return std::nextafter(cycle_m_, 0.0);
}

PersonState PedestrianPath::at(double t_s) const {
  bool standing = false;
  const double s = arcLengthAt(t_s, &standing);
  // Segment k spans [cumulative_m_[k], cumulative_m_[k+1]).
  auto it = std::upper_bound(cumulative_m_.begin(), cumulative_m_.end(), s);
  std::size_t k =
      static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - cumulative_m_.begin() - 1, 0));
  k = std::min(k, points_.size() - 2);
  const Eigen::Vector2d a = points_[k], b = points_[k + 1];
  const double len = (b - a).norm();
  const Eigen::Vector2d dir = (b - a) / len;
  PersonState st;
  st.position_m = a + dir * (s - cumulative_m_[k]);
  st.velocity_mps = standing ? Eigen::Vector2d::Zero() : Eigen::Vector2d(dir * spec_.speed_mps);
  st.heading_rad = std::atan2(dir.y(), dir.x());
  st.body.center_xy = st.position_m;
  st.body.yaw_rad = st.heading_rad;
  st.body.length_m = body_.depth_m;  // along the walking direction
  st.body.width_m = body_.width_m;
  st.body.z_min_m = 0.0;
  st.body.z_max_m = body_.height_m;
  return st;
}

}  // namespace sf::sim
