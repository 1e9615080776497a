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

PersonState PedestrianPath::at(double t_s) const {
  double s = std::fmod(spec_.phase * cycle_m_ + spec_.speed_mps * t_s, cycle_m_);
  if (s < 0.0) s += cycle_m_;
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
  st.velocity_mps = dir * spec_.speed_mps;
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
