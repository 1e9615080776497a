#include "planner_core/planning/global_route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace sf::planning {

RouteGrid::RouteGrid(const geometry::Aabb& bounds, const RouteParams& params) : params_(params) {
  const Eigen::Vector3d size = bounds.max - bounds.min;
  res_ = params.resolution_m;
  const double area = std::max(size.x(), 0.0) * std::max(size.y(), 0.0);
  if (area / (res_ * res_) > params.max_cells) res_ = std::sqrt(area / params.max_cells);
  origin_ = bounds.min.head<2>();
  nx_ = std::max(1, static_cast<int>(std::ceil(size.x() / res_)));
  ny_ = std::max(1, static_cast<int>(std::ceil(size.y() / res_)));
  occupied_.assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_), 0);
  clearance_.assign(occupied_.size(), static_cast<float>(params.prefer_clearance_m + 1.0));
}

bool RouteGrid::cellOf(const Eigen::Vector2d& p, int* ix, int* iy) const {
  const Eigen::Vector2d q = (p - origin_) / res_;
  *ix = static_cast<int>(std::floor(q.x()));
  *iy = static_cast<int>(std::floor(q.y()));
  return *ix >= 0 && *iy >= 0 && *ix < nx_ && *iy < ny_;
}

Eigen::Vector2d RouteGrid::centerOf(int ix, int iy) const {
  return origin_ + res_ * Eigen::Vector2d(ix + 0.5, iy + 0.5);
}

void RouteGrid::update(const std::vector<perception::LocalMap::ColumnSummary>& columns, double z0_m,
                       double slice_m) {
  if (empty()) return;
  z0_ = z0_m;
  slice_m_ = slice_m;
  // A cell covers several columns: what any of them saw occupied is occupied,
  // what they saw only free is free. Gather per cell first (sorted by cell).
  struct Touch {
    int cell;
    std::uint16_t occupied, seen;
  };
  std::vector<Touch> touched;
  touched.reserve(columns.size());
  for (const auto& c : columns) {
    int ix, iy;
    if (!cellOf(c.center_m, &ix, &iy)) continue;
    touched.push_back({index(ix, iy), c.occupied, c.seen});
  }
  std::sort(touched.begin(), touched.end(),
            [](const Touch& a, const Touch& b) { return a.cell < b.cell; });
  for (std::size_t i = 0; i < touched.size();) {
    std::uint16_t occ = 0, seen = 0;
    const int cell = touched[i].cell;
    for (; i < touched.size() && touched[i].cell == cell; ++i) {
      occ |= touched[i].occupied;
      seen |= touched[i].seen;
    }
    std::uint16_t& known = occupied_[static_cast<std::size_t>(cell)];
    known = static_cast<std::uint16_t>(occ | (known & ~seen));
  }
}

std::uint16_t RouteGrid::bandMask(const HeightBand& band) const {
  std::uint16_t mask = 0;
  for (int k = 0; k < 16; ++k) {
    const double lo = z0_ + k * slice_m_, hi = lo + slice_m_;
    if (hi > band.z_min_m && lo < band.z_max_m) mask |= static_cast<std::uint16_t>(1u << k);
  }
  return mask;
}

bool RouteGrid::blocked(const Eigen::Vector2d& p, const HeightBand& band) const {
  int ix, iy;
  if (!cellOf(p, &ix, &iy)) return true;
  return (occupied_[static_cast<std::size_t>(index(ix, iy))] & bandMask(band)) != 0;
}

double RouteGrid::clearance(const Eigen::Vector2d& p) const {
  int ix, iy;
  if (!cellOf(p, &ix, &iy)) return 0.0;
  return clearance_[static_cast<std::size_t>(index(ix, iy))];
}

void RouteGrid::updateClearance(std::uint16_t mask) {
  // Chamfer distance (1, sqrt 2) in two passes; the geofence's edge counts as
  // blocked. It overestimates the Euclidean distance by at most 8 %.
  const float cap = static_cast<float>(params_.prefer_clearance_m + 1.0);
  const float r = static_cast<float>(res_), d = static_cast<float>(res_ * std::sqrt(2.0));
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const std::size_t i = static_cast<std::size_t>(index(ix, iy));
      const bool edge = ix == 0 || iy == 0 || ix == nx_ - 1 || iy == ny_ - 1;
      clearance_[i] = (occupied_[i] & mask) ? 0.0f : (edge ? 0.5f * r : cap);
    }
  auto relax = [&](int ix, int iy, int jx, int jy, float w) {
    if (jx < 0 || jy < 0 || jx >= nx_ || jy >= ny_) return;
    float& c = clearance_[static_cast<std::size_t>(index(ix, iy))];
    c = std::min(c, clearance_[static_cast<std::size_t>(index(jx, jy))] + w);
  };
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      relax(ix, iy, ix - 1, iy, r);
      relax(ix, iy, ix, iy - 1, r);
      relax(ix, iy, ix - 1, iy - 1, d);
      relax(ix, iy, ix + 1, iy - 1, d);
    }
  for (int iy = ny_ - 1; iy >= 0; --iy)
    for (int ix = nx_ - 1; ix >= 0; --ix) {
      relax(ix, iy, ix + 1, iy, r);
      relax(ix, iy, ix, iy + 1, r);
      relax(ix, iy, ix + 1, iy + 1, d);
      relax(ix, iy, ix - 1, iy + 1, d);
    }
}

Route RouteGrid::route(const Eigen::Vector2d& from, const Eigen::Vector2d& to,
                       const HeightBand& band, double clearance_m) {
  Route out;
  if (empty()) return out;
  int sx, sy, gx, gy;
  if (!cellOf(from, &sx, &sy) || !cellOf(to, &gx, &gy)) return out;
  const std::uint16_t mask = bandMask(band);
  updateClearance(mask);
  const int start = index(sx, sy), goal = index(gx, gy);
  if (occupied_[static_cast<std::size_t>(goal)] & mask) return out;
  // Near the two ends a closer pass is allowed: the vehicle may be beside a
  // wall, and so may the goal.
  const double end_zone = clearance_m + 2.0 * res_;
  auto passable = [&](int ix, int iy) {
    const std::size_t i = static_cast<std::size_t>(index(ix, iy));
    if (occupied_[i] & mask) return false;
    if (clearance_[i] >= clearance_m) return true;
    const Eigen::Vector2d c = centerOf(ix, iy);
    return (c - from).norm() < end_zone || (c - to).norm() < end_zone;
  };
  auto heuristic = [&](int ix, int iy) {
    const double dx = std::abs(ix - gx), dy = std::abs(iy - gy);
    return res_ * (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
  };
  const std::size_t n = occupied_.size();
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  g[static_cast<std::size_t>(start)] = 0.0;
  open.push({heuristic(sx, sy), start});
  const double prefer = params_.prefer_clearance_m;
  while (!open.empty()) {
    const int cur = open.top().second;
    open.pop();
    if (closed[static_cast<std::size_t>(cur)]) continue;
    closed[static_cast<std::size_t>(cur)] = 1;
    if (cur == goal) {
      out.found = true;
      break;
    }
    if (++out.expansions > params_.max_expansions) break;
    const int cx = cur % nx_, cy = cur / nx_;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= nx_ || y >= ny_ || !passable(x, y)) continue;
        // No corner cutting between two blocked cells.
        if (dx && dy && (!passable(cx + dx, cy) || !passable(cx, cy + dy))) continue;
        const int nb = index(x, y);
        const double c = clearance_[static_cast<std::size_t>(nb)];
        const double step = res_ * ((dx && dy) ? std::sqrt(2.0) : 1.0) *
                            (1.0 + params_.wall_cost * std::max(0.0, (prefer - c) / prefer));
        const double ng = g[static_cast<std::size_t>(cur)] + step;
        if (ng < g[static_cast<std::size_t>(nb)]) {
          g[static_cast<std::size_t>(nb)] = ng;
          parent[static_cast<std::size_t>(nb)] = cur;
          open.push({ng + heuristic(x, y), nb});
        }
      }
  }
  if (!out.found) return out;
  std::vector<int> cells;
  for (int c = goal; c != -1; c = parent[static_cast<std::size_t>(c)]) cells.push_back(c);
  std::reverse(cells.begin(), cells.end());
  // Keep the turns only: a run of cells in one direction is one segment.
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (i > 0 && i + 1 < cells.size()) {
      const int a = cells[i - 1], b = cells[i], c = cells[i + 1];
      if (b - a == c - b) continue;
    }
    out.points.push_back(centerOf(cells[i] % nx_, cells[i] / nx_));
  }
  out.points.front() = from;
  out.points.back() = to;
  return out;
}

bool RouteGrid::segmentClear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double clearance_m,
                             double skip_m) const {
  const double len = (b - a).norm();
  const double step = 0.5 * res_;
  for (double s = std::min(skip_m, len); s <= len + 1e-9; s += step) {
    const Eigen::Vector2d p = len > 0 ? Eigen::Vector2d(a + (b - a) * (s / len)) : a;
    if (clearance(p) < clearance_m) return false;
  }
  return true;
}

Eigen::Vector2d RouteGrid::lookAhead(const Route& route, const Eigen::Vector2d& from,
                                     double horizon_m, double clearance_m) const {
  if (route.points.empty()) return from;
  // The route's point nearest the vehicle, searched along its segments.
  std::size_t seg = 0;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d on = route.points.front();
  for (std::size_t i = 0; i + 1 < route.points.size(); ++i) {
    const Eigen::Vector2d a = route.points[i], b = route.points[i + 1];
    const double l2 = (b - a).squaredNorm();
    const double u = l2 > 0 ? std::clamp((from - a).dot(b - a) / l2, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d p = a + u * (b - a);
    if ((p - from).norm() < best) {
      best = (p - from).norm();
      seg = i;
      on = p;
    }
  }
  if (route.points.size() == 1) return route.points.front();
  // Walk ahead from there, sampling every half cell; keep the farthest sample
  // seen in a straight line.
  const double skip = std::min(clearance_m, best + 0.5 * res_);
  Eigen::Vector2d pick = route.points[std::min(seg + 1, route.points.size() - 1)];
  double walked = 0.0;
  Eigen::Vector2d prev = on;
  for (std::size_t i = seg + 1; i < route.points.size() && walked <= horizon_m; ++i) {
    const Eigen::Vector2d b = route.points[i];
    const double len = (b - prev).norm();
    for (double s = 0.5 * res_; s <= len + 1e-9; s += 0.5 * res_) {
      const Eigen::Vector2d p = prev + (b - prev) * (std::min(s, len) / std::max(len, 1e-9));
      if (walked + s > horizon_m) break;
      if (segmentClear(from, p, clearance_m, skip)) {
        pick = p;
      }
    }
    if (segmentClear(from, b, clearance_m, skip) && walked + len <= horizon_m) {
      pick = b;
    }
    walked += len;
    prev = b;
  }
  return pick;
}

}  // namespace sf::planning
