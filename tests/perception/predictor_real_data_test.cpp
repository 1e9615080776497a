// The predictor on real pedestrian tracks (ETH hotel and univ), benchmarks.md §5.

#include "bench/predictor_eval.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace sf::bench {
namespace {

const std::string kData = std::string(SAFEFLIGHT_SOURCE_DIR) + "/tests/data/pedestrians/";

PredictorEvalParams defaults() {  // the eval-predictor command's defaults
  PredictorEvalParams p;
  p.kf.meas_sigma_m = 0.15;
  p.kf.accel_noise_mps2 = 0.3;
  return p;
}

TEST(PredictorOnRealTracks, ConstantVelocityAnchorMatchesTheLiterature) {
  const auto hotel = readTracks(kData + "eth_hotel.csv");
  const auto s = evaluatePredictor(hotel, hotel, defaults());
  EXPECT_GT(s.windows, 1000u);
  EXPECT_NEAR(s.cv_ade_m, 0.34, 0.01);  // docs/benchmarks.md: 0.34 / 0.66
  EXPECT_NEAR(s.cv_fde_m, 0.66, 0.01);
}

TEST(PredictorOnRealTracks, NeverWorseThanConstantVelocityOnCleanTracks) {
  for (const char* f : {"eth_hotel.csv", "eth_univ.csv"}) {
    const auto tracks = readTracks(kData + f);
    const auto s = evaluatePredictor(tracks, tracks, defaults());
    EXPECT_LE(s.ade_m, s.cv_ade_m) << f;
    EXPECT_LE(s.fde_m, s.cv_fde_m) << f;
  }
}

TEST(PredictorOnRealTracks, FortyPercentBetterWithNoisyObservations) {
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
