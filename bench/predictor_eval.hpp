#pragma once
// Prediction on real pedestrian tracks (docs/benchmarks.md §5): windows of
// obs + pred consecutive samples per person; the project's Kalman filter and
// predictor see the observed part and extrapolate; ADE/FDE against the truth.
// Two constant-velocity anchors are computed beside it: velocity from the last
// two observations (what most papers call CV), and a least-squares line through
// all the observed samples, extrapolated (the strongest simple anchor on noisy
// observations, where the last two points amplify the noise).

#include "planner_core/perception/kalman_filter.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sf::bench {

struct TrackSample {
  double t_s = 0.0;
  int id = 0;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
};

/// Reads `t_s,id,x_m,y_m` rows (with a header line). Throws std::runtime_error
/// naming the file and line for anything malformed.
std::vector<TrackSample> readTracks(const std::string& path);

struct PredictorEvalParams {
  int obs = 8;
  int pred = 12;
  double sample_dt_s = 0.4;
  double added_noise_sigma_m =
      0.0;  ///< Gaussian noise added to observed positions (truth stays clean)
  std::uint64_t seed = 1;
  /// Gaussian smoothing of every track (observations and truth) before the
  /// windows are cut, sigma in samples; 0 keeps the tracks as recorded.
  double smooth_sigma_samples = 0.0;
  perception::KalmanParams kf;
};

struct PredictorScores {
  std::size_t windows = 0;
  double ade_m = 0.0, fde_m = 0.0;        ///< the project's predictor
  double cv_ade_m = 0.0, cv_fde_m = 0.0;  ///< constant velocity from the last two observations
  double ls_ade_m = 0.0, ls_fde_m = 0.0;  ///< a least-squares line through the observations
};

/// The least-squares line p(t) = a + b t through `obs` (sampled dt apart, the
/// last at t = 0), evaluated at t = tau.
Eigen::Vector2d leastSquaresExtrapolation(const std::vector<Eigen::Vector2d>& obs, double dt,
                                          double tau);

/// Each track's runs of evenly spaced samples smoothed by a Gaussian of
/// `sigma_samples` (truncated at 3 sigma, renormalised at a run's ends).
std::vector<TrackSample> smoothTracks(const std::vector<TrackSample>& samples, double dt,
                                      double sigma_samples);

/// `observed` may carry noise; errors are measured against `truth` (same t and
/// id). Pass the same vector twice for clean tracks.
PredictorScores evaluatePredictor(const std::vector<TrackSample>& observed,
                                  const std::vector<TrackSample>& truth,
                                  const PredictorEvalParams& params);

}  // namespace sf::bench
