#include "planner_core/planning/unseen_reach.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

namespace sf::planning {

void UnseenReach::update(const perception::LocalMap& map, int recent_frames, double t_s,
                         const std::vector<geometry::Aabb>& tracked,
                         const Eigen::Vector2d& uav_xy) {
  const int slice_voxels = 3;
  map.summarizeColumns(slice_voxels, params_.wall_logodds, &columns_, std::max(1, recent_frames));
  update(columns_, map.sliceFloorM(), slice_voxels * map.params().resolution_m,
         map.windowMin().head<2>(), map.windowMax().head<2>(), t_s, tracked, uav_xy);
}

void UnseenReach::realign(const Eigen::Vector2i& lo, const Eigen::Vector2i& size) {
  if (lo == origin_ && size.x() == nx_ && size.y() == ny_) return;
  std::vector<std::uint8_t> next(
      static_cast<std::size_t>(size.x()) * static_cast<std::size_t>(size.y()), 1);
  for (int y = 0; y < size.y(); ++y)
    for (int x = 0; x < size.x(); ++x) {
      const int ox = lo.x() + x - origin_.x(), oy = lo.y() + y - origin_.y();
      if (ox < 0 || oy < 0 || ox >= nx_ || oy >= ny_) continue;
      next[static_cast<std::size_t>(y * size.x() + x)] =
          possible_[static_cast<std::size_t>(index(ox, oy))];
    }
  possible_ = std::move(next);
  origin_ = lo;
  nx_ = size.x();
  ny_ = size.y();
}

bool UnseenReach::cellOf(const Eigen::Vector2d& p, int* ix, int* iy) const {
  *ix = static_cast<int>(std::floor(p.x() / params_.resolution_m)) - origin_.x();
  *iy = static_cast<int>(std::floor(p.y() / params_.resolution_m)) - origin_.y();
  return *ix >= 0 && *iy >= 0 && *ix < nx_ && *iy < ny_;
}

void UnseenReach::update(const std::vector<perception::LocalMap::ColumnSummary>& columns,
                         double z0_m, double slice_m, const Eigen::Vector2d& window_min,
                         const Eigen::Vector2d& window_max, double t_s,
                         const std::vector<geometry::Aabb>& tracked,
                         const Eigen::Vector2d& uav_xy) {
  const double res = params_.resolution_m;
  const Eigen::Vector2i lo(static_cast<int>(std::floor(window_min.x() / res + 1e-9)),
                           static_cast<int>(std::floor(window_min.y() / res + 1e-9)));
  const Eigen::Vector2i hi(static_cast<int>(std::ceil(window_max.x() / res - 1e-9)),
                           static_cast<int>(std::ceil(window_max.y() / res - 1e-9)));
  realign(lo, (hi - lo).cwiseMax(1));
  const std::size_t n = possible_.size();

  // What the camera reached since the last update: walls, and places where
  // nobody stands (a person would have stopped the ray).
  std::uint16_t band = 0;
  for (int k = 0; k < 16; ++k) {
    const double zlo = z0_m + k * slice_m, zhi = zlo + slice_m;
    if (zhi > params_.z_min_m && zlo < params_.z_max_m) band |= static_cast<std::uint16_t>(1u << k);
  }
  wall_.assign(n, 0);
  std::vector<std::uint8_t> ruled_out(n, 0);
  for (const auto& c : columns) {
    int ix = 0, iy = 0;
    if (!cellOf(c.center_m, &ix, &iy)) continue;
    const auto i = static_cast<std::size_t>(index(ix, iy));
    wall_[i] |= (c.occupied & band) != 0;
    ruled_out[i] |= (c.recent & band) != 0;
  }
  auto ruleOut = [&](const Eigen::Vector2d& mn, const Eigen::Vector2d& mx) {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    cellOf(mn, &x0, &y0);
    cellOf(mx, &x1, &y1);
    for (int y = std::max(0, y0); y <= std::min(ny_ - 1, y1); ++y)
      for (int x = std::max(0, x0); x <= std::min(nx_ - 1, x1); ++x)
        ruled_out[static_cast<std::size_t>(index(x, y))] = 1;
  };
  for (const auto& b : tracked) ruleOut(b.min.head<2>(), b.max.head<2>());
  const Eigen::Vector2d own = Eigen::Vector2d::Constant(params_.own_radius_m);
  ruleOut(uav_xy - own, uav_xy + own);

  // Time passed: whoever could be somewhere may have walked on. A possible
  // cell is one a person could be anywhere in; a cell's neighbours (8, not
  // past a wall's corner) hold everything within resolution_m of it, so the
  // set grows a neighbour step per resolution_m walked, rounded up: never
  // slower than person_speed_mps (docs/safety.md).
  const double dt = last_t_s_ < 0.0 ? 0.0 : std::clamp(t_s - last_t_s_, 0.0, 5.0);
  last_t_s_ = t_s;
  const int steps =
      std::min(100, static_cast<int>(std::ceil(params_.person_speed_mps * dt / res - 1e-6)));
  std::vector<std::uint8_t> next;
  for (int k = 0; k < steps; ++k) {
    next = possible_;
    for (int y = 0; y < ny_; ++y)
      for (int x = 0; x < nx_; ++x) {
        const auto i = static_cast<std::size_t>(index(x, y));
        if (possible_[i] || wall_[i]) continue;
        for (int dy = -1; dy <= 1 && !next[i]; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if ((!dx && !dy) || qx < 0 || qy < 0 || qx >= nx_ || qy >= ny_) continue;
            if (!possible_[static_cast<std::size_t>(index(qx, qy))]) continue;
            if (dx && dy &&
                (wall_[static_cast<std::size_t>(index(qx, y))] ||
                 wall_[static_cast<std::size_t>(index(x, qy))]))
              continue;  // not through a wall's corner
            next[i] = 1;
            break;
          }
      }
    possible_.swap(next);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (wall_[i] || ruled_out[i]) possible_[i] = 0;
  // Beyond the window nothing is known: its border stays possible.
  for (int x = 0; x < nx_; ++x)
    for (int y : {0, ny_ - 1}) {
      const auto i = static_cast<std::size_t>(index(x, y));
      if (!wall_[i]) possible_[i] = 1;
    }
  for (int y = 0; y < ny_; ++y)
    for (int x : {0, nx_ - 1}) {
      const auto i = static_cast<std::size_t>(index(x, y));
      if (!wall_[i]) possible_[i] = 1;
    }

  distanceFrom(possible_, &distance_);
}

void UnseenReach::distanceFrom(const std::vector<std::uint8_t>& sources,
                               std::vector<float>* out) const {
  // Around walls (Dijkstra, 8-connected, not through a wall's corner).
  const std::size_t n = sources.size();
  const auto cap = static_cast<float>(params_.max_distance_m);
  std::vector<float>& dist = *out;
  dist.assign(n, cap);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  for (std::size_t i = 0; i < n; ++i)
    if (sources[i]) {
      dist[i] = 0.0f;
      open.push({0.0f, static_cast<int>(i)});
    }
  const auto step = static_cast<float>(params_.resolution_m);
  const auto diag = static_cast<float>(params_.resolution_m * std::sqrt(2.0));
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > dist[static_cast<std::size_t>(i)]) continue;
    const int cx = i % nx_, cy = i / nx_;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_) continue;
        const auto j = static_cast<std::size_t>(index(x, y));
        if (wall_[j]) continue;
        if (dx && dy &&
            (wall_[static_cast<std::size_t>(index(cx + dx, cy))] ||
             wall_[static_cast<std::size_t>(index(cx, cy + dy))]))
          continue;
        const float nd = d + ((dx && dy) ? diag : step);
        if (nd < dist[j]) {
          dist[j] = nd;
          open.push({nd, static_cast<int>(j)});
        }
      }
  }
}

double UnseenReach::nearest(const Eigen::Vector2d& p, Eigen::Vector2d* toward,
                            double look_m) const {
  int ix = 0, iy = 0;
  if (empty() || !cellOf(p, &ix, &iy)) {
    if (toward) *toward = p;
    return 0.0;
  }
  const double res = params_.resolution_m;
  const double d = possible_[static_cast<std::size_t>(index(ix, iy))]
                       ? 0.0
                       : static_cast<double>(distance_[static_cast<std::size_t>(index(ix, iy))]);
  if (toward) {
    // Down the distance, cell by cell, as far as look_m or the possible set.
    int x = ix, y = iy;
    Eigen::Vector2d at = p;
    for (int k = 0; k < 200; ++k) {
      const float here = distance_[static_cast<std::size_t>(index(x, y))];
      if (here <= 0.0f) break;
      int bx = x, by = y;
      float best = here;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if ((!dx && !dy) || qx < 0 || qy < 0 || qx >= nx_ || qy >= ny_) continue;
          const auto j = static_cast<std::size_t>(index(qx, qy));
          if (wall_[j]) continue;
          if (distance_[j] < best) {
            best = distance_[j];
            bx = qx;
            by = qy;
          }
        }
      if (bx == x && by == y) break;
      x = bx;
      y = by;
      const Eigen::Vector2d c((origin_.x() + x + 0.5) * res, (origin_.y() + y + 0.5) * res);
      if ((c - p).norm() > look_m) break;
      at = c;
    }
    *toward = at;
  }
  return d;
}

double UnseenReach::openDistance(const Eigen::Vector2d& from, double bearing_rad,
                                 double max_m) const {
  const Eigen::Vector2d dir(std::cos(bearing_rad), std::sin(bearing_rad));
  const double step = 0.5 * params_.resolution_m;
  for (double s = step; s <= max_m; s += step) {
    int ix = 0, iy = 0;
    if (!cellOf(from + s * dir, &ix, &iy)) return max_m;  // beyond the grid: unknown
    if (wall_[static_cast<std::size_t>(index(ix, iy))]) return s;
  }
  return max_m;
}

std::vector<Eigen::Vector2d> UnseenReach::possibleCells() const {
  std::vector<Eigen::Vector2d> out;
  const double res = params_.resolution_m;
  for (int y = 0; y < ny_; ++y)
    for (int x = 0; x < nx_; ++x)
      if (possible_[static_cast<std::size_t>(index(x, y))])
        out.push_back(
            Eigen::Vector2d((origin_.x() + x + 0.5) * res, (origin_.y() + y + 0.5) * res));
  return out;
}

}  // namespace sf::planning
