#include "planner_core/geometry/bspline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sf::geometry {

namespace {

// Rows of M (see the header) give the coefficients of 1, s, s^2, s^3.
constexpr double kM[4][4] = {{1.0 / 6, 4.0 / 6, 1.0 / 6, 0.0},
                             {-3.0 / 6, 0.0, 3.0 / 6, 0.0},
                             {3.0 / 6, -6.0 / 6, 3.0 / 6, 0.0},
                             {-1.0 / 6, 3.0 / 6, -3.0 / 6, 1.0 / 6}};

std::vector<Eigen::Vector3d> differences(const std::vector<Eigen::Vector3d>& p, double dt) {
  std::vector<Eigen::Vector3d> out;
  if (p.size() < 2) return out;
  out.reserve(p.size() - 1);
  for (std::size_t i = 0; i + 1 < p.size(); ++i) out.push_back((p[i + 1] - p[i]) / dt);
  return out;
}

double maxComponent(const std::vector<Eigen::Vector3d>& v) {
  double m = 0.0;
  for (const auto& x : v) m = std::max(m, x.cwiseAbs().maxCoeff());
  return m;
}

}  // namespace

UniformBspline::UniformBspline(std::vector<Eigen::Vector3d> control_points, double knot_interval_s,
                               double start_time_s)
    : q_(std::move(control_points)), dt_(knot_interval_s), t0_(start_time_s) {
  if (q_.size() < 4)
    throw std::invalid_argument("a cubic B-spline needs at least 4 control points");
  if (!(dt_ > 0.0)) throw std::invalid_argument("the knot interval must be positive");
}

int UniformBspline::segmentAt(double t) const {
  const int i = static_cast<int>(std::floor((t - t0_) / dt_));
  return std::clamp(i, 0, segments() - 1);
}

Eigen::Vector3d UniformBspline::evaluate(double t, int derivative) const {
  if (empty()) return Eigen::Vector3d::Zero();
  t = std::clamp(t, t0_, endTime());
  const int i = segmentAt(t);
  const double s = (t - t0_) / dt_ - i;
  // d^k/dt^k of [1 s s^2 s^3], with ds/dt = 1/dt.
  double basis[4] = {0, 0, 0, 0};
  switch (derivative) {
    case 0:
      basis[0] = 1;
      basis[1] = s;
      basis[2] = s * s;
      basis[3] = s * s * s;
      break;
    case 1:
      basis[1] = 1 / dt_;
      basis[2] = 2 * s / dt_;
      basis[3] = 3 * s * s / dt_;
      break;
    case 2:
      basis[2] = 2 / (dt_ * dt_);
      basis[3] = 6 * s / (dt_ * dt_);
      break;
    case 3:
      basis[3] = 6 / (dt_ * dt_ * dt_);
      break;
    default:
      return Eigen::Vector3d::Zero();
  }
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int j = 0; j < 4; ++j) {
    double w = 0;
    for (int k = 0; k < 4; ++k) w += basis[k] * kM[k][j];
    out += w * q_[static_cast<std::size_t>(i + j)];
  }
  return out;
}

std::vector<Eigen::Vector3d> UniformBspline::velocityControlPoints() const {
  return differences(q_, dt_);
}
std::vector<Eigen::Vector3d> UniformBspline::accelerationControlPoints() const {
  return differences(velocityControlPoints(), dt_);
}
std::vector<Eigen::Vector3d> UniformBspline::jerkControlPoints() const {
  return differences(accelerationControlPoints(), dt_);
}
double UniformBspline::maxVelocityComponent() const {
  return maxComponent(velocityControlPoints());
}
double UniformBspline::maxAccelerationComponent() const {
  return maxComponent(accelerationControlPoints());
}

std::array<Eigen::Vector3d, 3> UniformBspline::startControlPoints(const Eigen::Vector3d& p,
                                                                  const Eigen::Vector3d& v,
                                                                  const Eigen::Vector3d& a,
                                                                  double dt) {
  // p = (Q0 + 4 Q1 + Q2)/6, v = (Q2 - Q0)/(2 dt), a = (Q0 - 2 Q1 + Q2)/dt^2.
  const Eigen::Vector3d q1 = p - a * dt * dt / 6.0;
  return {q1 - v * dt + a * dt * dt / 2.0, q1, q1 + v * dt + a * dt * dt / 2.0};
}

}  // namespace sf::geometry
