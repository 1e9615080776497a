#include "planner_core/perception/hungarian.hpp"

#include "planner_core/util/rng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <numeric>

namespace sf::perception {
namespace {

double totalCost(const Eigen::MatrixXd& c, const std::vector<int>& a) {
  double s = 0;
  for (int i = 0; i < static_cast<int>(a.size()); ++i)
    if (a[i] >= 0) s += c(i, a[i]);
  return s;
}

// Every injective map of the smaller side into the larger one.
double bruteForce(const Eigen::MatrixXd& c) {
  const bool wide = c.rows() <= c.cols();
  const Eigen::MatrixXd m = wide ? c : Eigen::MatrixXd(c.transpose());
  std::vector<int> cols(static_cast<std::size_t>(m.cols()));
  std::iota(cols.begin(), cols.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    double s = 0;
    for (int i = 0; i < m.rows(); ++i) s += m(i, cols[static_cast<std::size_t>(i)]);
    best = std::min(best, s);
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

// Partial matchings using only pairs <= gate; each unmatched row and column costs `gate`.
double bruteForceGated(const Eigen::MatrixXd& c, double gate) {
  const int n = static_cast<int>(c.rows()), m = static_cast<int>(c.cols());
  double best = std::numeric_limits<double>::infinity();
  std::vector<bool> used(static_cast<std::size_t>(m), false);
  std::function<void(int, double, int)> rec = [&](int i, double acc, int matched) {
    if (i == n) {
      best = std::min(best, acc + gate * (n - matched) + gate * (m - matched));
      return;
    }
    rec(i + 1, acc, matched);  // row i unmatched
    for (int j = 0; j < m; ++j)
      if (!used[static_cast<std::size_t>(j)] && c(i, j) <= gate) {
        used[static_cast<std::size_t>(j)] = true;
        rec(i + 1, acc + c(i, j), matched + 1);
        used[static_cast<std::size_t>(j)] = false;
      }
  };
  rec(0, 0.0, 0);
  return best;
}

TEST(Hungarian, MatchesBruteForceOnRandomMatrices) {
  util::Rng rng(17);
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = 1 + static_cast<int>(rng.next() % 6),
              cols = 1 + static_cast<int>(rng.next() % 6);
    Eigen::MatrixXd c(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
        c(i, j) = trial % 3 == 0 ? double(rng.next() % 4) : rng.uniform(0, 10);
    const std::vector<int> a = solveAssignment(c);
    ASSERT_EQ(static_cast<int>(a.size()), rows);
    std::vector<int> seen;
    for (int j : a)
      if (j >= 0) seen.push_back(j);
    std::sort(seen.begin(), seen.end());
    EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end()) << "a column used twice";
    EXPECT_EQ(static_cast<int>(seen.size()), std::min(rows, cols));
    EXPECT_NEAR(totalCost(c, a), bruteForce(c), 1e-9) << "trial " << trial;
  }
}

TEST(Hungarian, GatedMatchesBruteForce) {
  util::Rng rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = static_cast<int>(rng.next() % 5), cols = static_cast<int>(rng.next() % 5);
    Eigen::MatrixXd c(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) c(i, j) = rng.uniform(0, 3);
    const double gate = 1.0;
    const std::vector<int> a = solveGatedAssignment(c, gate);
    int matched = 0;
    for (int i = 0; i < rows; ++i)
      if (a[static_cast<std::size_t>(i)] >= 0) {
        EXPECT_LE(c(i, a[static_cast<std::size_t>(i)]), gate);
        ++matched;
      }
    const double cost = totalCost(c, a) + gate * (rows - matched) + gate * (cols - matched);
    EXPECT_NEAR(cost, bruteForceGated(c, gate), 1e-9) << "trial " << trial;
  }
}

TEST(Hungarian, EmptyAndObviousCases) {
  EXPECT_TRUE(solveAssignment(Eigen::MatrixXd(0, 3)).empty());
  EXPECT_EQ(solveAssignment(Eigen::MatrixXd(2, 0)), (std::vector<int>{-1, -1}));
  Eigen::MatrixXd c(3, 3);
  c << 9, 1, 9, 1, 9, 9, 9, 9, 1;
  EXPECT_EQ(solveAssignment(c), (std::vector<int>{1, 0, 2}));
}

}  // namespace
}  // namespace sf::perception
