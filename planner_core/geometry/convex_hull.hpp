#pragma once
// 2D convex hulls (Andrew's monotone chain) and point-in-convex-polygon tests.

#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace sf::geometry {

using Polygon2 = std::vector<Eigen::Vector2d>;  ///< counter-clockwise, no repeated first vertex

/// Convex hull of `points`, counter-clockwise, collinear points dropped.
/// Fewer than 3 distinct points give the distinct points themselves.
inline Polygon2 convexHull(std::vector<Eigen::Vector2d> points) {
  std::sort(points.begin(), points.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  Polygon2 hull(2 * points.size());
  std::size_t k = 0;
  for (const auto& p : points) {  // lower chain
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {  // upper chain
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

/// Whether p lies inside or on the counter-clockwise convex polygon.
inline bool contains(const Polygon2& poly, const Eigen::Vector2d& p) {
  if (poly.size() < 3) return false;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % poly.size()];
    if ((b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()) < 0) return false;
  }
  return true;
}

/// A separating axis of two convex polygons (counter-clockwise, >= 1 vertex
/// each): a unit normal n and the gap, with max n.a < min n.b by `gap` > 0.
struct Separation {
  Eigen::Vector2d normal = Eigen::Vector2d::UnitX();
  double a_max = 0.0;  ///< max over A of n.a
  double b_min = 0.0;  ///< min over B of n.b
  double gap() const { return b_min - a_max; }
};

/// The best separating axis among the edge normals of both polygons (and the
/// centre-to-centre direction, for degenerate polygons). The polygons are
/// disjoint iff the returned gap is positive (separating axis theorem).
inline Separation separatingAxis(const Polygon2& a, const Polygon2& b) {
  Separation best;
  best.a_max = 1e300;
  best.b_min = -1e300;
  auto consider = [&](Eigen::Vector2d n) {
    const double len = n.norm();
    if (len < 1e-12) return;
    n /= len;
    double amax = -1e300, bmin = 1e300;
    for (const auto& p : a) amax = std::max(amax, n.dot(p));
    for (const auto& p : b) bmin = std::min(bmin, n.dot(p));
    if (bmin - amax > best.gap()) best = {n, amax, bmin};
  };
  auto edges = [&](const Polygon2& poly) {
    if (poly.size() < 2) return;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d e = poly[(i + 1) % poly.size()] - poly[i];
      consider(Eigen::Vector2d(e.y(), -e.x()));
      consider(Eigen::Vector2d(-e.y(), e.x()));
    }
  };
  edges(a);
  edges(b);
  Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cb = Eigen::Vector2d::Zero();
  for (const auto& p : a) ca += p;
  for (const auto& p : b) cb += p;
  if (!a.empty() && !b.empty())
    consider(cb / static_cast<double>(b.size()) - ca / static_cast<double>(a.size()));
  return best;
}

}  // namespace sf::geometry
