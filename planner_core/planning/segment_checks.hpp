#pragma once
// Safety checks of one B-spline segment through its convex hull (paper §3.3):
// the hull of the segment's four control points against the static map and
// against a moving obstacle's prism over the segment's time interval.

#include "planner_core/geometry/convex_hull.hpp"
#include "planner_core/planning/planning_problem.hpp"

#include <optional>

namespace sf::planning {

/// Whether the segment with control points q[0..3] keeps `clearance` from the
/// static map: first the hull's bounding ball against the distance field; if
/// that is not conclusive, samples of the curve itself.
bool segmentClearOfMap(const Eigen::Vector3d* q, const geometry::DistanceMap& map,
                       double clearance);

/// A plane n.x + d = 0 with the obstacle on its positive side (n.O + d >= 1) and
/// the segment's control points on the negative side (n.Q + d <= -1), when the
/// two hulls are disjoint; nullopt when they overlap.
struct SeparatingPlane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  double d = 0.0;
};
std::optional<SeparatingPlane> separateFromObstacle(const Eigen::Vector3d* q,
                                                    const perception::PredictedHull& hull);

/// Whether separateFromObstacle would find a plane, decided first by the cheap
/// tests (above the prism; bounding boxes apart in x or y, by more than 1e-6 m)
/// that settle most pairs in the search; the rest go to the separating axes.
bool segmentSeparated(const Eigen::Vector3d* q, const perception::PredictedHull& hull);

/// A prism prepared for the many segments the search tests against it (its
/// footprint's axes and extents computed once). The hull must outlive it.
struct PreparedHull {
  explicit PreparedHull(const perception::PredictedHull& h) : hull(&h), footprint(h.footprint) {}
  const perception::PredictedHull* hull;
  geometry::PreparedPolygon footprint;
};
/// The same answer as segmentSeparated(q, *hull.hull), faster.
bool segmentSeparated(const Eigen::Vector3d* q, const PreparedHull& hull);

}  // namespace sf::planning
