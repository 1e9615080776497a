#include "planner_core/planning/segment_checks.hpp"

#include <algorithm>
#include <array>
#include <span>

namespace sf::planning {

namespace {
// Uniform cubic B-spline basis (see geometry/bspline.hpp).
Eigen::Vector3d segmentPoint(const Eigen::Vector3d* q, double s) {
  const double s2 = s * s, s3 = s2 * s;
  const double b0 = (1 - 3 * s + 3 * s2 - s3) / 6, b1 = (4 - 6 * s2 + 3 * s3) / 6;
  const double b2 = (1 + 3 * s + 3 * s2 - 3 * s3) / 6, b3 = s3 / 6;
  return b0 * q[0] + b1 * q[1] + b2 * q[2] + b3 * q[3];
}

// The footprint of a segment's convex hull: its four control points' hull in
// the plane, without allocating (the search asks for it at every expansion).
struct SegmentFootprint {
  std::array<Eigen::Vector2d, 4> points;
  std::array<Eigen::Vector2d, 8> hull;
  std::size_t size;
  explicit SegmentFootprint(const Eigen::Vector3d* q)
      : points{q[0].head<2>(), q[1].head<2>(), q[2].head<2>(), q[3].head<2>()},
        size(geometry::convexHullInto(points.data(), points.size(), hull.data())) {}
  std::span<const Eigen::Vector2d> polygon() const { return {hull.data(), size}; }
};
constexpr double kMinGap = 1e-9;  ///< apart by less is touching
}  // namespace

bool segmentClearOfMap(const Eigen::Vector3d* q, const geometry::DistanceMap& map,
                       double clearance) {
  const Eigen::Vector3d c = 0.25 * (q[0] + q[1] + q[2] + q[3]);
  double r = 0.0;
  for (int i = 0; i < 4; ++i) r = std::max(r, (q[i] - c).norm());
  if (map.distance(c) >= r + clearance) return true;  // the whole hull is clear
  for (int k = 0; k <= 6; ++k)
    if (map.distance(segmentPoint(q, k / 6.0)) < clearance) return false;
  return true;
}

std::optional<SeparatingPlane> separateFromObstacle(const Eigen::Vector3d* q,
                                                    const perception::PredictedHull& hull) {
  double q_zmin = q[0].z();
  for (int i = 1; i < 4; ++i) q_zmin = std::min(q_zmin, q[i].z());
  if (q_zmin > hull.z_max_m) {  // above the obstacle: a horizontal plane separates
    const double mid = 0.5 * (q_zmin + hull.z_max_m), half_gap = 0.5 * (q_zmin - hull.z_max_m);
    // n = (0, 0, -1/h): n.O + d >= 1 below, n.Q + d <= -1 above.
    return SeparatingPlane{Eigen::Vector3d(0, 0, -1.0 / half_gap), mid / half_gap};
  }
  const SegmentFootprint a(q);
  const geometry::Separation sep = geometry::separatingAxis(a.polygon(), hull.footprint);
  if (sep.gap() <= kMinGap) return std::nullopt;
  // Scale the vertical plane so that the gap maps to [-1, 1].
  const double half_gap = 0.5 * sep.gap(), mid = 0.5 * (sep.a_max + sep.b_min);
  SeparatingPlane p;
  p.n = Eigen::Vector3d(sep.normal.x(), sep.normal.y(), 0.0) / half_gap;
  p.d = -mid / half_gap;
  return p;
}

bool segmentSeparated(const Eigen::Vector3d* q, const perception::PredictedHull& hull) {
  return segmentSeparated(q, PreparedHull(hull));
}

bool segmentSeparated(const Eigen::Vector3d* q, const PreparedHull& prepared) {
  const perception::PredictedHull& hull = *prepared.hull;
  double q_zmin = q[0].z();
  Eigen::Vector2d lo = q[0].head<2>(), hi = lo;
  for (int i = 1; i < 4; ++i) {
    q_zmin = std::min(q_zmin, q[i].z());
    lo = lo.cwiseMin(q[i].head<2>());
    hi = hi.cwiseMax(q[i].head<2>());
  }
  if (q_zmin > hull.z_max_m) return true;
  const Eigen::Vector2d& f_lo = prepared.footprint.box_lo;
  const Eigen::Vector2d& f_hi = prepared.footprint.box_hi;
  constexpr double kApart = 1e-6;
  if (f_lo.x() - hi.x() > kApart || lo.x() - f_hi.x() > kApart || f_lo.y() - hi.y() > kApart ||
      lo.y() - f_hi.y() > kApart)
    return true;
  return geometry::apartBy(SegmentFootprint(q).polygon(), prepared.footprint, kMinGap);
}

}  // namespace sf::planning
