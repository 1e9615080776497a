// `safeflight eval-predictor`: the project's Kalman filter and predictor on real
// pedestrian tracks, against two constant-velocity anchors.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/paths.hpp"
#include "bench/predictor_eval.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>

namespace sf::app {

using namespace sf::bench;

int evalPredictor(const Args& args) {
  cli::ArgParser p(
      "safeflight eval-predictor --tracks FILE [--truth FILE] [options]",
      "Windows of OBS + PRED consecutive samples per pedestrian (t_s,id,x_m,y_m CSV);\n"
      "the Kalman filter sees the observed part, the predictor extrapolates, and the\n"
      "errors against the truth are averaged: ADE over the predicted steps, FDE at\n"
      "the last. Two constant-velocity anchors are reported beside it: the velocity\n"
      "of the last two observations, and a least-squares line through all of them.\n"
      "--noise adds Gaussian noise to the observations only.");
  p.option("tracks", "FILE", "observed tracks CSV")
      .option("truth", "FILE", "clean tracks to measure against (default: --tracks)", "")
      .option("obs", "N", "observed samples per window", "8")
      .option("pred", "N", "predicted samples per window", "12")
      .option("dt", "SECONDS", "sample spacing", "0.4")
      .option("noise", "SIGMA_M", "Gaussian noise added to observed positions", "0")
      .option("seed", "N", "seed of the added noise", "1")
      .option("smooth", "SIGMA", "Gaussian smoothing of every track first, sigma in samples", "0")
      .option("filter", "adaptive|fixed",
              "adaptive: the measurement sigma estimated from the innovations;\n"
              "fixed: --meas-sigma taken as known (the tracker's filter)",
              "adaptive")
      .option("meas-sigma", "M", "the fixed filter's measurement sigma", "0.15")
      .option("sigma-range", "LO,HI", "the adaptive filter's range of measurement sigmas", "")
      .option("accel-sigma", "MPS2", "the filter's acceleration noise", "0.3")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  PredictorEvalParams params;
  params.obs = static_cast<int>(p.getInt("obs"));
  params.pred = static_cast<int>(p.getInt("pred"));
  params.sample_dt_s = p.getDouble("dt");
  params.added_noise_sigma_m = p.getDouble("noise");
  params.seed = static_cast<std::uint64_t>(p.getInt("seed"));
  params.smooth_sigma_samples = p.getDouble("smooth");
  params.kf.meas_sigma_m = p.getDouble("meas-sigma");
  params.kf.accel_noise_mps2 = p.getDouble("accel-sigma");
  const std::string filter = p.get("filter");
  if (filter != "adaptive" && filter != "fixed")
    throw cli::UsageError("--filter must be adaptive or fixed, not '" + filter + "'");
  params.kf.adaptive = filter == "adaptive";
  if (const std::string range = p.get("sigma-range"); !range.empty()) {
    double lo = 0, hi = 0;
    char comma = 0;
    std::istringstream in(range);
    if (!(in >> lo >> comma >> hi) || comma != ',' || lo <= 0 || hi < lo)
      throw cli::UsageError("--sigma-range must be LO,HI with 0 < LO <= HI, not '" + range + "'");
    params.kf.meas_sigma_min_m = lo;
    params.kf.meas_sigma_max_m = hi;
  }
  if (params.obs < 2 || params.obs > 100) throw cli::UsageError("--obs must be in [2, 100]");
  if (params.pred < 1 || params.pred > 200) throw cli::UsageError("--pred must be in [1, 200]");
  if (params.sample_dt_s <= 0) throw cli::UsageError("--dt must be > 0");
  if (params.added_noise_sigma_m < 0) throw cli::UsageError("--noise must be >= 0");
  if (params.smooth_sigma_samples < 0 || params.smooth_sigma_samples > 20)
    throw cli::UsageError("--smooth must be in [0, 20] samples");
  if (params.kf.meas_sigma_m <= 0 || params.kf.accel_noise_mps2 <= 0)
    throw cli::UsageError("--meas-sigma and --accel-sigma must be > 0");

  const auto observed = readTracks(paths::resolve(p.get("tracks")));
  const auto truth = p.get("truth").empty() ? observed : readTracks(paths::resolve(p.get("truth")));
  const PredictorScores s = evaluatePredictor(observed, truth, params);
  std::fprintf(stderr, "%zu windows (%d observed, %d predicted, %.2f s apart)\n", s.windows,
               params.obs, params.pred, params.sample_dt_s);
  std::fprintf(stderr, "%-22s %8s %8s\n", "predictor", "ADE m", "FDE m");
  std::fprintf(stderr, "%-22s %8.3f %8.3f\n",
               params.kf.adaptive ? "Kalman, adaptive" : "Kalman, fixed sigma", s.ade_m, s.fde_m);
  std::fprintf(stderr, "%-22s %8.3f %8.3f\n", "CV, last two points", s.cv_ade_m, s.cv_fde_m);
  std::fprintf(stderr, "%-22s %8.3f %8.3f\n", "CV, least-squares fit", s.ls_ade_m, s.ls_fde_m);
  const double strongest = std::min(s.cv_ade_m, s.ls_ade_m);
  if (strongest > 0)
    std::fprintf(stderr, "ADE %+.1f %% vs the stronger anchor (%s)\n",
                 100 * (s.ade_m / strongest - 1),
                 s.ls_ade_m <= s.cv_ade_m ? "least-squares fit" : "last two points");
  if (p.has("json"))
    std::cout << nlohmann::json{{"windows", s.windows},   {"ade_m", s.ade_m},
                                {"fde_m", s.fde_m},       {"cv_ade_m", s.cv_ade_m},
                                {"cv_fde_m", s.cv_fde_m}, {"ls_ade_m", s.ls_ade_m},
                                {"ls_fde_m", s.ls_fde_m}}
                     .dump(2)
              << "\n";
  return s.windows > 0 ? 0 : 1;
}

}  // namespace sf::app
