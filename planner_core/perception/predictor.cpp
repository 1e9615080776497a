#include "planner_core/perception/predictor.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sf::perception {

std::vector<Eigen::Vector3d> PredictedHull::vertices() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(2 * footprint.size());
  for (double z : {z_min_m, z_max_m})
    for (const auto& p : footprint) out.emplace_back(p.x(), p.y(), z);
  return out;
}

PredictedPosition Predictor::at(const Track& track, double t_s) const {
  // Covariance after tau: A P A^T (the estimate's own uncertainty, growing with
  // tau^2 P_vv) plus the process noise of a walker's unmodelled acceleration.
  const double tau = std::max(0.0, t_s - track.last_update_s);
  const auto A = ConstantVelocityKF::transition(tau);
  const Eigen::Matrix4d P = A * track.kf.covariance() * A.transpose() +
                            ConstantVelocityKF::processNoise(tau, params_.walker_accel_sigma_mps2);
  PredictedPosition out;
  out.t_s = t_s;
  out.position_m = (A * track.kf.state()).head<2>();
  const Eigen::Matrix2d S = P.topLeftCorner<2, 2>();
  const double lmax =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S, Eigen::EigenvaluesOnly).eigenvalues()(1);
  out.sigma_m = std::sqrt(std::max(0.0, lmax));
  return out;
}

std::vector<PredictedPosition> Predictor::path(const Track& track, double t_now_s, double step_s,
                                               int steps) const {
  std::vector<PredictedPosition> out;
  out.reserve(static_cast<std::size_t>(std::max(0, steps)));
  for (int k = 1; k <= steps; ++k) out.push_back(at(track, t_now_s + k * step_s));
  return out;
}

double Predictor::radius(const Track& track, double t_s) const {
  const double sigma = std::min(params_.max_sigma_m, at(track, t_s).sigma_m);
  return 0.5 * track.width_m + params_.extra_margin_m + params_.sigma_scale * sigma;
}

PredictedHull Predictor::hull(const Track& track, double t0_s, double t1_s) const {
  PredictedHull h;
  h.t0_s = t0_s;
  h.t1_s = t1_s;
  h.z_min_m = 0.0;
  h.z_max_m = track.height_m + params_.extra_margin_m;
  const int n = std::max(3, params_.disc_vertices);
  const double circumscribe = 1.0 / std::cos(std::numbers::pi / n);
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(2 * static_cast<std::size_t>(n));
  for (double t : {t0_s, t1_s}) {
    const Eigen::Vector2d c = at(track, t).position_m;
    const double r = radius(track, t) * circumscribe;
    for (int k = 0; k < n; ++k) {
      const double a = 2.0 * std::numbers::pi * k / n;
      pts.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a));
    }
  }
  h.footprint = geometry::convexHull(std::move(pts));
  return h;
}

}  // namespace sf::perception
