#include "planner_core/perception/hungarian.hpp"

#include <limits>

namespace sf::perception {

namespace {

// rows <= cols. Classic potentials formulation, 1-based internally.
std::vector<int> solveWide(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows()), m = static_cast<int>(a.cols());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);  // p[j]: row matched to column j
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, inf);
    std::vector<char> used(m + 1, false);
    do {
      used[j0] = true;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {  // augment along the path
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(n, -1);
  for (int j = 1; j <= m; ++j)
    if (p[j] != 0) row_to_col[p[j] - 1] = j - 1;
  return row_to_col;
}

}  // namespace

std::vector<int> solveAssignment(const Eigen::MatrixXd& cost) {
  if (cost.rows() == 0 || cost.cols() == 0) return std::vector<int>(cost.rows(), -1);
  if (cost.rows() <= cost.cols()) return solveWide(cost);
  const std::vector<int> col_to_row = solveWide(cost.transpose());
  std::vector<int> row_to_col(cost.rows(), -1);
  for (int j = 0; j < static_cast<int>(col_to_row.size()); ++j)
    if (col_to_row[j] >= 0) row_to_col[col_to_row[j]] = j;
  return row_to_col;
}

std::vector<int> solveGatedAssignment(const Eigen::MatrixXd& cost, double gate) {
  // Pad with one "stay unassigned" column per row and one per column, each at the
  // gate price: a pair above the gate is then never better than leaving both free.
  const int n = static_cast<int>(cost.rows()), m = static_cast<int>(cost.cols());
  const double big = 1e6 * (gate + 1.0);
  Eigen::MatrixXd padded = Eigen::MatrixXd::Constant(n + m, m + n, big);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) padded(i, j) = cost(i, j) <= gate ? cost(i, j) : big;
  for (int i = 0; i < n; ++i) padded(i, m + i) = gate;  // row i unassigned
  for (int j = 0; j < m; ++j) padded(n + j, j) = gate;  // column j unassigned
  padded.bottomRightCorner(m, n).setZero();             // dummy to dummy: free
  const std::vector<int> full = solveAssignment(padded);
  std::vector<int> out(n, -1);
  for (int i = 0; i < n; ++i)
    if (full[i] >= 0 && full[i] < m && cost(i, full[i]) <= gate) out[i] = full[i];
  return out;
}

}  // namespace sf::perception
