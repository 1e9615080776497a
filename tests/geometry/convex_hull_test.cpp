// The separating-axis test against a prepared polygon (geometry/convex_hull.hpp):
// the same answer, bit for bit, as the test that recomputes both polygons'
// axes, over random pairs near contact, degenerate polygons included.

#include "planner_core/geometry/convex_hull.hpp"
#include "planner_core/util/rng.hpp"

#include <gtest/gtest.h>

namespace sf::geometry {
namespace {

Polygon2 randomPolygon(util::Rng& rng, const Eigen::Vector2d& c, int points, double r) {
  std::vector<Eigen::Vector2d> pts;
  for (int k = 0; k < points; ++k)
    pts.push_back(c + Eigen::Vector2d(rng.uniform(-r, r), rng.uniform(-r, r)));
  return convexHull(std::move(pts));
}

TEST(ConvexHull, APreparedPolygonSeparatesExactlyAsTheFullTest) {
  util::Rng rng(5);
  int apart = 0, not_apart = 0;
  for (int trial = 0; trial < 40000; ++trial) {
    // Sizes 1 to 12 points (a point, a segment, polygons), near each other.
    const Polygon2 a = randomPolygon(rng, {rng.uniform(-1, 1), rng.uniform(-1, 1)},
                                     1 + static_cast<int>(rng.uniform(0, 4)), 0.4);
    const Polygon2 b = randomPolygon(rng, {rng.uniform(-1, 1), rng.uniform(-1, 1)},
                                     1 + static_cast<int>(rng.uniform(0, 12)), 0.6);
    const PreparedPolygon pb(b);
    // Gaps about the size of the polygons' distance: both answers occur.
    const double gap = trial % 2 ? 1e-9 : rng.uniform(0.0, 0.3);
    const bool full = apartBy(std::span<const Eigen::Vector2d>(a), b, gap);
    ASSERT_EQ(apartBy(a, pb, gap), full) << "trial " << trial;
    (full ? apart : not_apart) += 1;
  }
  EXPECT_GT(apart, 8000);
  EXPECT_GT(not_apart, 5000);
  // Touching exactly: an edge shared, a corner on an edge.
  const Polygon2 sq = convexHull({{0, 0}, {1, 0}, {1, 1}, {0, 1}});
  const Polygon2 right = convexHull({{1, 0}, {2, 0}, {2, 1}, {1, 1}});
  const Polygon2 corner = convexHull({{1, 0.5}, {2, 0}, {2, 1}});
  for (const Polygon2* other : {&right, &corner}) {
    EXPECT_FALSE(apartBy(sq, PreparedPolygon(*other), 1e-9));
    EXPECT_EQ(apartBy(sq, PreparedPolygon(*other), -1e-9),
              apartBy(std::span<const Eigen::Vector2d>(sq), *other, -1e-9));
  }
}

}  // namespace
}  // namespace sf::geometry
