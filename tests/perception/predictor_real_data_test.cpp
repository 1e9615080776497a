// The predictor on real pedestrian tracks (ETH hotel and univ), benchmarks.md §5.

#include "bench/predictor_eval.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace sf::bench {
namespace {

const std::string kData = std::string(SAFEFLIGHT_SOURCE_DIR) + "/tests/data/pedestrians/";

PredictorEvalParams defaults() {  // the eval-predictor command's defaults
  PredictorEvalParams p;
  p.kf.adaptive = true;
  p.kf.meas_sigma_m = 0.15;
  p.kf.accel_noise_mps2 = 0.3;
  return p;
}

PredictorEvalParams fixedFilter() {  // --filter fixed
  PredictorEvalParams p = defaults();
  p.kf.adaptive = false;
  return p;
}

TEST(PredictorAnchors, TheLeastSquaresLineIsTheRegressionOfTheObservations) {
  // Against Eigen's own least-squares solve of [1 t] [a; b] = p.
  std::vector<Eigen::Vector2d> obs;
  for (int k = 0; k < 8; ++k)
    obs.emplace_back(0.3 * k + std::sin(1.7 * k), -0.2 * k + std::cos(2.3 * k));
  const double dt = 0.4;
  Eigen::MatrixXd A(8, 2);
  Eigen::MatrixXd P(8, 2);
  for (int k = 0; k < 8; ++k) {
    A(k, 0) = 1.0;
    A(k, 1) = -(7 - k) * dt;
    P.row(k) = obs[static_cast<std::size_t>(k)].transpose();
  }
  const Eigen::MatrixXd coef = A.colPivHouseholderQr().solve(P);
  for (double tau : {0.0, 0.4, 4.8}) {
    const Eigen::Vector2d expected = (coef.row(0) + tau * coef.row(1)).transpose();
    EXPECT_LT((leastSquaresExtrapolation(obs, dt, tau) - expected).norm(), 1e-12) << tau;
  }
}

TEST(PredictorAnchors, BothAnchorsAreExactOnAStraightWalkAndOnlyTheFitSmoothsNoise) {
  std::vector<TrackSample> walk;
  for (int k = 0; k < 60; ++k) walk.push_back({0.4 * k, 1, {1.0 + 0.52 * k, 2.0 - 0.12 * k}});
  const auto clean = evaluatePredictor(walk, walk, defaults());
  EXPECT_EQ(clean.windows, 41u);  // 60 - 20 + 1
  EXPECT_LT(clean.cv_ade_m, 1e-9);
  EXPECT_LT(clean.ls_ade_m, 1e-9);
  EXPECT_LT(clean.ade_m, 0.05);
  // With noise on the observations the last two points amplify it; the fit does not.
  PredictorEvalParams noisy = defaults();
  noisy.added_noise_sigma_m = 0.1;
  const auto n = evaluatePredictor(walk, walk, noisy);
  EXPECT_GT(n.cv_ade_m, 2.0 * n.ls_ade_m);
}

TEST(PredictorOnRealTracks, AFilterToldTheNoiseOfTheRecordingBeatsBothAnchors) {
  for (const char* f : {"eth_hotel.csv", "eth_univ.csv"}) {
    const auto tracks = readTracks(kData + f);
    const auto s = evaluatePredictor(tracks, tracks, fixedFilter());
    EXPECT_GT(s.windows, 1000u) << f;
    EXPECT_LE(s.ade_m, std::min(s.cv_ade_m, s.ls_ade_m)) << f;
    EXPECT_LE(s.fde_m, std::min(s.cv_fde_m, s.ls_fde_m)) << f;
  }
}

TEST(PredictorOnRealTracks, TheFixedFilterLagsOnSmoothTracksAndTheAdaptiveOneDoesNot) {
  // The same tracks smoothed (a Gaussian of two samples): the filter told
  // sigma = 0.15 m trusts its model too long and forecasts worse than the last
  // two points; the one that estimates the noise forecasts better than them.
  for (const char* f : {"eth_hotel.csv", "eth_univ.csv"}) {
    const auto tracks = readTracks(kData + f);
    PredictorEvalParams fixed = fixedFilter(), adaptive = defaults();
    fixed.smooth_sigma_samples = adaptive.smooth_sigma_samples = 2.0;
    const auto a = evaluatePredictor(tracks, tracks, fixed);
    const auto b = evaluatePredictor(tracks, tracks, adaptive);
    EXPECT_GT(a.ade_m, 1.1 * a.cv_ade_m) << f;
    EXPECT_LT(b.ade_m, b.cv_ade_m) << f << ": " << b.ade_m << " vs " << b.cv_ade_m;
  }
}

TEST(PredictorOnRealTracks, TheAdaptiveFilterBeatsConstantVelocityOnTracksAsRecorded) {
  for (const char* f : {"eth_hotel.csv", "eth_univ.csv"}) {
    const auto tracks = readTracks(kData + f);
    const auto s = evaluatePredictor(tracks, tracks, defaults());
    EXPECT_LT(s.ade_m, 0.9 * s.cv_ade_m) << f;
    EXPECT_LT(s.fde_m, 0.9 * s.cv_fde_m) << f;
  }
}

TEST(PredictorOnRealTracks, SmoothingIsGaussianWithinEachRun) {
  // Away from a run's ends (3 sigma) a straight walk is unchanged, the kernel
  // being symmetric; a zig-zag is flattened onto its centre line.
  std::vector<TrackSample> walk, zigzag;
  for (int k = 0; k < 30; ++k) {
    walk.push_back({0.4 * k, 1, {0.5 * k, 1.0}});
    zigzag.push_back({0.4 * k, 2, {0.5 * k, k % 2 ? 0.2 : -0.2}});
  }
  const auto w = smoothTracks(walk, 0.4, 2.0);
  ASSERT_EQ(w.size(), walk.size());
  for (std::size_t k = 6; k + 6 < w.size(); ++k) EXPECT_LT((w[k].p - walk[k].p).norm(), 1e-9) << k;
  for (const auto& s : w) EXPECT_NEAR(s.p.y(), 1.0, 1e-12);
  const auto z = smoothTracks(zigzag, 0.4, 2.0);
  for (std::size_t k = 6; k + 6 < z.size(); ++k) EXPECT_LT(std::abs(z[k].p.y()), 0.01) << k;
}

TEST(PredictorOnRealTracks, FortyPercentBetterThanTheLastTwoPointsWithNoisyObservations) {
  // Against the weak anchor only: against the least-squares line the filter is
  // about even on univ and worse on hotel (docs/benchmarks.md).
  for (const char* f : {"eth_hotel.csv", "eth_univ.csv"}) {
    const auto tracks = readTracks(kData + f);
    PredictorEvalParams p = defaults();
    p.added_noise_sigma_m = 0.1;
    p.seed = 7;
    const auto s = evaluatePredictor(tracks, tracks, p);
    EXPECT_LE(s.ade_m, 0.6 * s.cv_ade_m) << f << ": " << s.ade_m << " vs " << s.cv_ade_m;
  }
}

TEST(PredictorOnRealTracks, MalformedFileIsAClearError) {
  EXPECT_THROW(readTracks("/nonexistent.csv"), std::runtime_error);
  const std::string bad = ::testing::TempDir() + "bad_tracks.csv";
  { std::ofstream(bad) << "t_s,id,x_m,y_m\n0.0,1,2.0,3.0\n0.4,1,oops,3.0\n"; }
  try {
    readTracks(bad);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sf::bench
