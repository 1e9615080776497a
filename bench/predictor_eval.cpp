#include "bench/predictor_eval.hpp"

#include "planner_core/perception/predictor.hpp"
#include "planner_core/util/rng.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sf::bench {

std::vector<TrackSample> readTracks(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open tracks file " + path);
  std::vector<TrackSample> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || (line_no == 1 && line.rfind("t_s", 0) == 0)) continue;
    std::stringstream ss(line);
    TrackSample s;
    char c1 = 0, c2 = 0, c3 = 0;
    if (!(ss >> s.t_s >> c1 >> s.id >> c2 >> s.p.x() >> c3 >> s.p.y()) || c1 != ',' || c2 != ',' ||
        c3 != ',')
      throw std::runtime_error(path + ":" + std::to_string(line_no) +
                               ": expected t_s,id,x_m,y_m, got '" + line + "'");
    out.push_back(s);
  }
  return out;
}

namespace {

using Series = std::vector<TrackSample>;

// Per id, runs of samples spaced exactly one step apart.
std::vector<Series> runsOf(const std::vector<TrackSample>& samples, double dt) {
  std::map<int, Series> by_id;
  for (const auto& s : samples) by_id[s.id].push_back(s);
  std::vector<Series> runs;
  for (auto& [id, series] : by_id) {
    std::sort(series.begin(), series.end(),
              [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
    Series run;
    for (const auto& s : series) {
      if (!run.empty() && std::abs(s.t_s - run.back().t_s - dt) > 0.25 * dt) {
        runs.push_back(std::move(run));
        run.clear();
      }
      run.push_back(s);
    }
    if (!run.empty()) runs.push_back(std::move(run));
  }
  return runs;
}

}  // namespace

std::vector<TrackSample> smoothTracks(const std::vector<TrackSample>& samples, double dt,
                                      double sigma_samples) {
  if (sigma_samples <= 0) return samples;
  const int half = static_cast<int>(std::ceil(3 * sigma_samples));
  std::vector<double> kernel;
  for (int k = -half; k <= half; ++k)
    kernel.push_back(std::exp(-0.5 * k * k / (sigma_samples * sigma_samples)));
  std::vector<TrackSample> out;
  out.reserve(samples.size());
  for (const Series& run : runsOf(samples, dt)) {
    const int n = static_cast<int>(run.size());
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      double weight = 0;
      for (int k = -half; k <= half; ++k) {
        if (i + k < 0 || i + k >= n) continue;
        const double w = kernel[static_cast<std::size_t>(k + half)];
        sum += w * run[static_cast<std::size_t>(i + k)].p;
        weight += w;
      }
      TrackSample s = run[static_cast<std::size_t>(i)];
      s.p = sum / weight;
      out.push_back(s);
    }
  }
  return out;
}

Eigen::Vector2d leastSquaresExtrapolation(const std::vector<Eigen::Vector2d>& obs, double dt,
                                          double tau) {
  const auto n = static_cast<double>(obs.size());
  if (obs.size() < 2) return obs.empty() ? Eigen::Vector2d::Zero() : obs.back();
  // Times -(n-1) dt .. 0; the normal equations of the line, centred on the mean time.
  double t_mean = 0;
  Eigen::Vector2d p_mean = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < obs.size(); ++k) {
    t_mean += -static_cast<double>(obs.size() - 1 - k) * dt;
    p_mean += obs[k];
  }
  t_mean /= n;
  p_mean /= n;
  double stt = 0;
  Eigen::Vector2d stp = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < obs.size(); ++k) {
    const double t = -static_cast<double>(obs.size() - 1 - k) * dt - t_mean;
    stt += t * t;
    stp += t * (obs[k] - p_mean);
  }
  const Eigen::Vector2d v = stp / stt;
  return p_mean + v * (tau - t_mean);
}

PredictorScores evaluatePredictor(const std::vector<TrackSample>& observed_as_recorded,
                                  const std::vector<TrackSample>& truth_as_recorded,
                                  const PredictorEvalParams& P) {
  const auto observed = smoothTracks(observed_as_recorded, P.sample_dt_s, P.smooth_sigma_samples);
  const auto truth = smoothTracks(truth_as_recorded, P.sample_dt_s, P.smooth_sigma_samples);
  std::map<std::pair<long long, int>, Eigen::Vector2d> observed_at;
  util::Rng rng(P.seed);
  for (const auto& s : observed) {
    Eigen::Vector2d p = s.p;
    if (P.added_noise_sigma_m > 0)
      p += Eigen::Vector2d(rng.normal(0, P.added_noise_sigma_m),
                           rng.normal(0, P.added_noise_sigma_m));
    observed_at[{std::llround(s.t_s * 1000), s.id}] = p;
  }
  PredictorScores r;
  const perception::Predictor predictor;
  const int len = P.obs + P.pred;
  for (const Series& run : runsOf(truth, P.sample_dt_s)) {
    for (std::size_t start = 0; start + len <= run.size(); ++start) {
      std::vector<Eigen::Vector2d> obs;
      for (int k = 0; k < P.obs; ++k) {
        const auto& s = run[start + k];
        const auto it = observed_at.find({std::llround(s.t_s * 1000), s.id});
        if (it == observed_at.end()) break;
        obs.push_back(it->second);
      }
      if (static_cast<int>(obs.size()) != P.obs) continue;

      perception::Track track;
      track.kf = perception::ConstantVelocityKF(P.kf, obs[0]);
      for (int k = 1; k < P.obs; ++k) {
        track.kf.predict(P.sample_dt_s);
        track.kf.update(obs[k]);
      }
      track.last_update_s = 0.0;
      const Eigen::Vector2d cv_v = (obs[P.obs - 1] - obs[P.obs - 2]) / P.sample_dt_s;
      double ade = 0, cv_ade = 0, fde = 0, cv_fde = 0, ls_ade = 0, ls_fde = 0;
      for (int k = 1; k <= P.pred; ++k) {
        const Eigen::Vector2d truth_p = run[start + P.obs - 1 + k].p;
        const double tau = k * P.sample_dt_s;
        const double e = (predictor.at(track, tau).position_m - truth_p).norm();
        const double e_cv = (obs[P.obs - 1] + cv_v * tau - truth_p).norm();
        const double e_ls = (leastSquaresExtrapolation(obs, P.sample_dt_s, tau) - truth_p).norm();
        ade += e;
        cv_ade += e_cv;
        ls_ade += e_ls;
        if (k == P.pred) {
          fde = e;
          cv_fde = e_cv;
          ls_fde = e_ls;
        }
      }
      r.ade_m += ade / P.pred;
      r.cv_ade_m += cv_ade / P.pred;
      r.ls_ade_m += ls_ade / P.pred;
      r.fde_m += fde;
      r.cv_fde_m += cv_fde;
      r.ls_fde_m += ls_fde;
      ++r.windows;
    }
  }
  if (r.windows > 0) {
    const double n = static_cast<double>(r.windows);
    r.ade_m /= n;
    r.fde_m /= n;
    r.cv_ade_m /= n;
    r.cv_fde_m /= n;
    r.ls_ade_m /= n;
    r.ls_fde_m /= n;
  }
  return r;
}

}  // namespace sf::bench
