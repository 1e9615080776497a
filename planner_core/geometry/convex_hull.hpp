#pragma once
// 2D convex hulls (Andrew's monotone chain) and point-in-convex-polygon tests.

#include <Eigen/Core>

#include <algorithm>
#include <span>
#include <vector>

namespace sf::geometry {

using Polygon2 = std::vector<Eigen::Vector2d>;  ///< counter-clockwise, no repeated first vertex

/// Convex hull of the n points at `points` (sorted in place), written to `out`
/// (room for 2n points), counter-clockwise, collinear points dropped; returns
/// its size. Fewer than 3 distinct points give the distinct points themselves.
inline std::size_t convexHullInto(Eigen::Vector2d* points, std::size_t n, Eigen::Vector2d* out) {
  std::sort(points, points + n, [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  n = static_cast<std::size_t>(std::unique(points, points + n) - points);
  if (n < 3) {
    std::copy(points, points + n, out);
    return n;
  }
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {  // lower chain
    while (k >= 2 && cross(out[k - 2], out[k - 1], points[i]) <= 0) --k;
    out[k++] = points[i];
  }
  for (std::size_t i = n - 1, lower = k + 1; i-- > 0;) {  // upper chain
    while (k >= lower && cross(out[k - 2], out[k - 1], points[i]) <= 0) --k;
    out[k++] = points[i];
  }
  return k - 1;
}

/// Convex hull of `points`, counter-clockwise, collinear points dropped.
/// Fewer than 3 distinct points give the distinct points themselves.
inline Polygon2 convexHull(std::vector<Eigen::Vector2d> points) {
  Polygon2 hull(2 * points.size());
  hull.resize(convexHullInto(points.data(), points.size(), hull.data()));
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

namespace detail {
/// The polygons' extents along axis n (normalized here): max over A, min over
/// B. False for a degenerate axis.
inline bool extentsAlong(Eigen::Vector2d n, std::span<const Eigen::Vector2d> a,
                         std::span<const Eigen::Vector2d> b, Separation* out) {
  const double len = n.norm();
  if (len < 1e-12) return false;
  n /= len;
  double amax = -1e300, bmin = 1e300;
  for (const auto& p : a) amax = std::max(amax, n.dot(p));
  for (const auto& p : b) bmin = std::min(bmin, n.dot(p));
  *out = {n, amax, bmin};
  return true;
}

/// Calls f on each axis the separating-axis test tries: both normals of every
/// edge of A, then of B, then the centre-to-centre direction (for degenerate
/// polygons). Stops when f returns true.
template <class F>
void forEachAxis(std::span<const Eigen::Vector2d> a, std::span<const Eigen::Vector2d> b, F&& f) {
  for (const auto poly : {a, b}) {
    if (poly.size() < 2) continue;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d e = poly[(i + 1) % poly.size()] - poly[i];
      if (f(Eigen::Vector2d(e.y(), -e.x())) || f(Eigen::Vector2d(-e.y(), e.x()))) return;
    }
  }
  if (a.empty() || b.empty()) return;
  Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cb = Eigen::Vector2d::Zero();
  for (const auto& p : a) ca += p;
  for (const auto& p : b) cb += p;
  f(Eigen::Vector2d(cb / static_cast<double>(b.size()) - ca / static_cast<double>(a.size())));
}
}  // namespace detail

/// The best separating axis among the edge normals of both polygons (and the
/// centre-to-centre direction, for degenerate polygons). The polygons are
/// disjoint iff the returned gap is positive (separating axis theorem).
inline Separation separatingAxis(std::span<const Eigen::Vector2d> a,
                                 std::span<const Eigen::Vector2d> b) {
  Separation best;
  best.a_max = 1e300;
  best.b_min = -1e300;
  detail::forEachAxis(a, b, [&](const Eigen::Vector2d& n) {
    Separation s;
    if (detail::extentsAlong(n, a, b, &s) && s.gap() > best.gap()) best = s;
    return false;
  });
  return best;
}

/// Whether separatingAxis(a, b).gap() > min_gap, the same axes tried the same
/// way, but stopping at the first that is enough (the planner's yes-or-no test).
inline bool apartBy(std::span<const Eigen::Vector2d> a, std::span<const Eigen::Vector2d> b,
                    double min_gap) {
  bool apart = false;
  detail::forEachAxis(a, b, [&](const Eigen::Vector2d& n) {
    Separation s;
    apart = detail::extentsAlong(n, a, b, &s) && s.gap() > min_gap;
    return apart;
  });
  return apart;
}

/// A polygon tested against many others (a person's prism in the planner's
/// search): the unit normals of its edges, one per edge (the test also tries
/// the opposite), and its extents along each, computed once. For a prepared b,
/// apartBy(a, b, gap) answers exactly as apartBy(a, b.points, gap): the same
/// axes, the same floating-point values (the opposite normal's extents are the
/// negated ones, exactly), in about a third of the products.
struct PreparedPolygon {
  std::span<const Eigen::Vector2d> points;  ///< not owned: must outlive this
  std::vector<Eigen::Vector2d> normals;     ///< of the non-degenerate edges
  std::vector<double> lo, hi;               ///< min and max of n.b over the polygon
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Vector2d box_lo = Eigen::Vector2d::Constant(1e300), box_hi = -box_lo;

  explicit PreparedPolygon(std::span<const Eigen::Vector2d> b) : points(b) {
    for (const auto& p : b) {
      sum += p;
      box_lo = box_lo.cwiseMin(p);
      box_hi = box_hi.cwiseMax(p);
    }
    if (b.size() < 2) return;
    for (std::size_t i = 0; i < b.size(); ++i) {
      const Eigen::Vector2d e = b[(i + 1) % b.size()] - b[i];
      Eigen::Vector2d n(e.y(), -e.x());
      const double len = n.norm();
      if (len < 1e-12) continue;
      n /= len;
      double mn = 1e300, mx = -1e300;
      for (const auto& p : b) {
        mn = std::min(mn, n.dot(p));
        mx = std::max(mx, n.dot(p));
      }
      normals.push_back(n);
      lo.push_back(mn);
      hi.push_back(mx);
    }
  }
};

namespace detail {
/// Min and max of n.p over the points.
inline void extents(const Eigen::Vector2d& n, std::span<const Eigen::Vector2d> pts, double* mn,
                    double* mx) {
  *mn = 1e300;
  *mx = -1e300;
  for (const auto& p : pts) {
    const double d = n.dot(p);
    *mn = std::min(*mn, d);
    *mx = std::max(*mx, d);
  }
}
}  // namespace detail

inline bool apartBy(std::span<const Eigen::Vector2d> a, const PreparedPolygon& b, double min_gap) {
  // Along n the gap is min n.b - max n.a; along -n it is (-max n.b) - (-min n.a).
  double amin, amax, bmin, bmax;
  if (a.size() >= 2)
    for (std::size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector2d e = a[(i + 1) % a.size()] - a[i];
      Eigen::Vector2d n(e.y(), -e.x());
      const double len = n.norm();
      if (len < 1e-12) continue;
      n /= len;
      detail::extents(n, a, &amin, &amax);
      detail::extents(n, b.points, &bmin, &bmax);
      if (bmin - amax > min_gap || (-bmax) - (-amin) > min_gap) return true;
    }
  for (std::size_t k = 0; k < b.normals.size(); ++k) {
    detail::extents(b.normals[k], a, &amin, &amax);
    if (b.lo[k] - amax > min_gap || (-b.hi[k]) - (-amin) > min_gap) return true;
  }
  if (a.empty() || b.points.empty()) return false;
  Eigen::Vector2d ca = Eigen::Vector2d::Zero();
  for (const auto& p : a) ca += p;
  Separation s;
  return detail::extentsAlong(Eigen::Vector2d(b.sum / static_cast<double>(b.points.size()) -
                                              ca / static_cast<double>(a.size())),
                              a, b.points, &s) &&
         s.gap() > min_gap;
}

}  // namespace sf::geometry
