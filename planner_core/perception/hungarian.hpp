#pragma once
// Minimum-cost assignment (Kuhn–Munkres, the Hungarian method) in O(n^2 m) with
// row and column potentials and shortest augmenting paths.

#include <Eigen/Core>

#include <vector>

namespace sf::perception {

/// For a rows x cols cost matrix, the assignment minimizing the total cost with
/// every row (if rows <= cols) or every column (if rows > cols) assigned.
/// Returns, per row, its column or -1. Costs must be finite.
std::vector<int> solveAssignment(const Eigen::MatrixXd& cost);

/// As solveAssignment, but pairs whose cost exceeds `gate` are left unassigned
/// (they are priced so that no gated pair is ever preferred over leaving rows free).
std::vector<int> solveGatedAssignment(const Eigen::MatrixXd& cost, double gate);

}  // namespace sf::perception
