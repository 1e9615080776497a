#include "planner_core/planning/phantom_field.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

namespace sf::planning {

namespace {
constexpr std::uint8_t kClear = 0, kWall = 1, kSource = 2;
}

void PhantomField::update(const perception::LocalMap& map, double rate_hz,
                          const std::vector<geometry::Aabb>& tracked, const Eigen::Vector2d& uav_xy,
                          const Eigen::Vector2d& travel_dir) {
  const int slice_voxels = 3;
  const int recent_frames = std::max(1, static_cast<int>(std::lround(params_.recent_s * rate_hz)));
  map.summarizeColumns(slice_voxels, params_.wall_logodds, &columns_, recent_frames);
  update(columns_, map.sliceFloorM(), slice_voxels * map.params().resolution_m,
         map.windowMin().head<2>(), map.windowMax().head<2>(), tracked, uav_xy, travel_dir);
}

void PhantomField::update(const std::vector<perception::LocalMap::ColumnSummary>& columns,
                          double z0_m, double slice_m, const Eigen::Vector2d& window_min,
                          const Eigen::Vector2d& window_max,
                          const std::vector<geometry::Aabb>& tracked, const Eigen::Vector2d& uav_xy,
                          const Eigen::Vector2d& travel_dir) {
  const double res = params_.resolution_m;
  origin_ = window_min;
  nx_ = std::max(1, static_cast<int>(std::ceil((window_max.x() - window_min.x()) / res)));
  ny_ = std::max(1, static_cast<int>(std::ceil((window_max.y() - window_min.y()) / res)));
  const std::size_t n = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  std::uint16_t band = 0;
  for (int k = 0; k < 16; ++k) {
    const double lo = z0_m + k * slice_m, hi = lo + slice_m;
    if (hi > params_.z_min_m && lo < params_.z_max_m) band |= static_cast<std::uint16_t>(1u << k);
  }
  // What the columns say, per cell: a wall if any is one, clear if any was
  // reached lately, a possible person otherwise (never seen included).
  state_.assign(n, kSource);
  std::vector<std::uint8_t> wall(n, 0), recent(n, 0);
  for (const auto& c : columns) {
    const Eigen::Vector2d q = (c.center_m - origin_) / res;
    const int ix = static_cast<int>(std::floor(q.x())), iy = static_cast<int>(std::floor(q.y()));
    if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) continue;
    const std::size_t i = static_cast<std::size_t>(index(ix, iy));
    wall[i] |= (c.occupied & band) != 0;
    recent[i] |= (c.recent & band) != 0;
  }
  for (std::size_t i = 0; i < n; ++i) state_[i] = wall[i] ? kWall : (recent[i] ? kClear : kSource);
  for (const auto& b : tracked) {
    const int x0 = std::max(0, static_cast<int>(std::floor((b.min.x() - origin_.x()) / res)));
    const int y0 = std::max(0, static_cast<int>(std::floor((b.min.y() - origin_.y()) / res)));
    const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((b.max.x() - origin_.x()) / res)));
    const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((b.max.y() - origin_.y()) / res)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        auto& s = state_[static_cast<std::size_t>(index(x, y))];
        if (s == kSource) s = kClear;
      }
  }
  // Beyond the window nothing is known: its border is a possible person too.
  for (int x = 0; x < nx_; ++x)
    for (int y : {0, ny_ - 1}) {
      auto& s = state_[static_cast<std::size_t>(index(x, y))];
      if (s == kClear) s = kSource;
    }
  for (int y = 0; y < ny_; ++y)
    for (int x : {0, nx_ - 1}) {
      auto& s = state_[static_cast<std::size_t>(index(x, y))];
      if (s == kClear) s = kSource;
    }

  // Distance around walls from the sources ahead (multi-source Dijkstra,
  // 8-connected).
  const float cap = static_cast<float>(params_.max_distance_m);
  distance_.assign(n, cap);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  const bool directed = travel_dir.squaredNorm() > 0.25;
  for (int y = 0; y < ny_; ++y)
    for (int x = 0; x < nx_; ++x) {
      const std::size_t i = static_cast<std::size_t>(index(x, y));
      if (state_[i] != kSource) continue;
      const Eigen::Vector2d c = origin_ + res * Eigen::Vector2d(x + 0.5, y + 0.5);
      if (directed) {
        const Eigen::Vector2d to = c - uav_xy;
        if (to.dot(travel_dir) < std::cos(params_.cone_half_rad) * to.norm()) continue;
      }
      distance_[i] = 0.0f;
      open.push({0.0f, static_cast<int>(i)});
    }
  const float step = static_cast<float>(res), diag = static_cast<float>(res * std::sqrt(2.0));
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > distance_[static_cast<std::size_t>(i)]) continue;
    const int cx = i % nx_, cy = i / nx_;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_) continue;
        const std::size_t j = static_cast<std::size_t>(index(x, y));
        if (state_[j] == kWall) continue;
        if (dx && dy &&
            (state_[static_cast<std::size_t>(index(cx + dx, cy))] == kWall ||
             state_[static_cast<std::size_t>(index(cx, cy + dy))] == kWall))
          continue;  // not through a wall's corner
        const float nd = d + ((dx && dy) ? diag : step);
        if (nd < distance_[j]) {
          distance_[j] = nd;
          open.push({nd, static_cast<int>(j)});
        }
      }
  }
}

double PhantomField::distance(const Eigen::Vector2d& p) const {
  if (empty()) return params_.max_distance_m;
  const double res = params_.resolution_m;
  const Eigen::Vector2d q = (p - origin_) / res;
  const int ix = static_cast<int>(std::floor(q.x())), iy = static_cast<int>(std::floor(q.y()));
  if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) return 0.0;  // outside the window: unknown
  // Never more than the true distance: 8-connected steps overestimate a
  // straight line by up to 8.24 %, and a point of the cell and a person in
  // the source cell may each be half a cell diagonal from its centre.
  const double raw = distance_[static_cast<std::size_t>(index(ix, iy))];
  return std::max(0.0, raw / 1.0824 - std::sqrt(2.0) * res);
}

bool PhantomField::outOfReach(const Eigen::Vector2d& p, double tau_s, double radius_m) const {
  if (!params_.enabled) return true;
  return distance(p) - radius_m - params_.person_radius_m >
         params_.person_speed_mps * (tau_s + params_.latency_s);
}

double PhantomField::safeSpeed(const Eigen::Vector2d& p, double radius_m, double accel_mps2,
                               double commit_s) const {
  if (!params_.enabled) return 1e9;
  // Flying at v toward a person coming at v_p: commit_s at v, then braking
  // (v / a, v^2 / 2a); the gap must stay open until the vehicle is at rest.
  const double vp = params_.person_speed_mps;
  const double gap =
      distance(p) - radius_m - params_.person_radius_m - vp * (commit_s + params_.latency_s);
  if (gap <= 0.0) return 0.0;
  const double b = commit_s + vp / accel_mps2;
  return accel_mps2 * (-b + std::sqrt(b * b + 2.0 * gap / accel_mps2));
}

std::vector<Eigen::Vector2d> PhantomField::sources() const {
  std::vector<Eigen::Vector2d> out;
  const double res = params_.resolution_m;
  for (int y = 0; y < ny_; ++y)
    for (int x = 0; x < nx_; ++x)
      if (distance_[static_cast<std::size_t>(index(x, y))] == 0.0f)
        out.push_back(origin_ + res * Eigen::Vector2d(x + 0.5, y + 0.5));
  return out;
}

}  // namespace sf::planning
