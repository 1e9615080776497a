#pragma once
// Uniform cubic B-splines (the trajectory representation of paper §3.3).
//
// With control points Q_0..Q_{n-1} and knot interval dt, segment i (i = 0..n-4)
// spans t in [t0 + i dt, t0 + (i+1) dt] and is a cubic in Q_i..Q_{i+3}:
//   p(s) = [1 s s^2 s^3] M [Q_i Q_{i+1} Q_{i+2} Q_{i+3}]^T,  s in [0, 1],
//   M = 1/6 [[1 4 1 0] [-3 0 3 0] [3 -6 3 0] [-1 3 -3 1]].
// Derivatives are B-splines of lower degree with control points
// V_i = (Q_{i+1} - Q_i)/dt, A_i = (V_{i+1} - V_i)/dt, J_i = (A_{i+1} - A_i)/dt,
// and by the convex-hull property segment i lies in the hull of Q_i..Q_{i+3},
// its velocity in the hull of V_i..V_{i+2}, its acceleration on [A_i, A_{i+1}].

#include <Eigen/Core>

#include <array>
#include <vector>

namespace sf::geometry {

class UniformBspline {
 public:
  UniformBspline() = default;
  /// At least 4 control points; dt > 0.
  UniformBspline(std::vector<Eigen::Vector3d> control_points, double knot_interval_s,
                 double start_time_s);

  bool empty() const { return q_.size() < 4; }
  double startTime() const { return t0_; }
  double endTime() const { return t0_ + duration(); }
  double duration() const { return empty() ? 0.0 : dt_ * static_cast<double>(q_.size() - 3); }
  double knotInterval() const { return dt_; }
  int segments() const { return empty() ? 0 : static_cast<int>(q_.size()) - 3; }
  const std::vector<Eigen::Vector3d>& controlPoints() const { return q_; }

  /// Value of the k-th derivative (0..3) at time t, clamped to [start, end].
  Eigen::Vector3d evaluate(double t, int derivative = 0) const;
  Eigen::Vector3d position(double t) const { return evaluate(t, 0); }
  Eigen::Vector3d velocity(double t) const { return evaluate(t, 1); }
  Eigen::Vector3d acceleration(double t) const { return evaluate(t, 2); }

  /// The segment that contains time t (clamped to the valid range).
  int segmentAt(double t) const;

  std::vector<Eigen::Vector3d> velocityControlPoints() const;
  std::vector<Eigen::Vector3d> accelerationControlPoints() const;
  std::vector<Eigen::Vector3d> jerkControlPoints() const;

  /// Largest |component| over the velocity (acceleration) control points: by the
  /// convex-hull property, a bound on |v| (|a|) per axis over the whole curve.
  double maxVelocityComponent() const;
  double maxAccelerationComponent() const;

  /// The three control points that make a curve start at position p with
  /// velocity v and acceleration a (at the start of its first segment).
  static std::array<Eigen::Vector3d, 3> startControlPoints(const Eigen::Vector3d& p,
                                                           const Eigen::Vector3d& v,
                                                           const Eigen::Vector3d& a, double dt);

 private:
  std::vector<Eigen::Vector3d> q_;
  double dt_ = 1.0;
  double t0_ = 0.0;
};

}  // namespace sf::geometry
