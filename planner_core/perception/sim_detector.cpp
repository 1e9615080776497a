#include "planner_core/perception/sim_detector.hpp"

#include "planner_core/util/rng.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sf::perception {

SimDetectorParams realisticSimDetectorParams(std::uint64_t seed) {
  SimDetectorParams p;
  p.seed = seed;
  // A detector at 15 Hz on a 30 Hz camera, its boxes 2 frames (67 ms) old.
  p.detect_every_n_frames = 2;
  p.latency_frames = 2;
  // Box errors. The persistent term is large because the lifter's depth
  // clustering absorbs most of a box's error: it stands for everything between
  // the image and the 3D centroid a real pipeline gets wrong (box, stereo edge
  // artefacts), calibrated to the paper's figure (docs/perception.md).
  p.edge_jitter_px = 1.0;
  p.edge_jitter_fraction = 0.02;
  p.persistent_fraction = 0.4;
  p.persistent_v_share = 0.25;
  p.persistent_frames = 30.0;
  p.truncated_jitter_gain = 2.5;
  p.miss_rate = 0.08;
  p.border_miss_rate = 0.35;
  p.occluded_miss_rate = 0.3;
  p.behind_person_miss_rate = 0.5;
  p.small_box_px = 40.0;
  p.small_miss_rate = 0.3;
  p.false_positives_per_frame = 0.02;
  p.lookalike_start_rate = 0.01;
  p.lookalike_mean_frames = 6.0;
  return p;
}

SimDetector::SimDetector(const SimDetectorParams& params) : params_(params) {}

std::vector<SimDetector::TruthBox> SimDetector::truthBoxes(
    const sensor::Image<std::uint16_t>& ids, const sensor::Image<std::uint16_t>* depth,
    const std::vector<TruthClass>& id_class, int min_pixels, int min_height_px) {
  struct Extent {
    int u0 = std::numeric_limits<int>::max(), v0 = std::numeric_limits<int>::max(), u1 = -1,
        v1 = -1;
    int count = 0;
    double depth_sum = 0;
    int depth_n = 0;
  };
  auto wanted = [&](std::uint16_t id) {
    return id < id_class.size() &&
           (id_class[id] == TruthClass::kPerson || id_class[id] == TruthClass::kLookalike);
  };
  std::vector<Extent> ext(id_class.size());
  for (int v = 0; v < ids.height; ++v) {
    const std::uint16_t* row = ids.data.data() + static_cast<std::size_t>(v) * ids.width;
    for (int u = 0; u < ids.width; ++u) {
      const std::uint16_t id = row[u];
      if (!wanted(id)) continue;
      Extent& e = ext[id];
      e.u0 = std::min(e.u0, u);
      e.u1 = std::max(e.u1, u);
      e.v0 = std::min(e.v0, v);
      e.v1 = std::max(e.v1, v);
      ++e.count;
      if (depth) {
        const std::uint16_t mm = depth->at(u, v);
        if (mm) {
          e.depth_sum += mm;
          ++e.depth_n;
        }
      }
    }
  }
  std::vector<TruthBox> out;
  for (std::size_t id = 0; id < ext.size(); ++id) {
    const Extent& e = ext[id];
    if (e.count < min_pixels || e.v1 - e.v0 + 1 < min_height_px) continue;
    TruthBox t;
    t.id = static_cast<std::uint16_t>(id);
    t.cls = id_class[id];
    t.box = {static_cast<float>(e.u0), static_cast<float>(e.v0), static_cast<float>(e.u1),
             static_cast<float>(e.v1)};
    t.pixels = e.count;
    const std::array<bool, 4> border = {e.u0 == 0, e.v0 == 0, e.u1 == ids.width - 1,
                                        e.v1 == ids.height - 1};
    t.at_border = border[0] || border[1] || border[2] || border[3];
    t.truncated = border;
    if (depth && e.depth_n > 0) {
      // An edge is cut by an occluder when most of the pixels just beyond it
      // belong to something nearer (the floor under the feet does not count).
      const double mean_mm = e.depth_sum / e.depth_n;
      auto occluderAt = [&](int u, int v, bool& by_person) {
        if (u < 0 || v < 0 || u >= ids.width || v >= ids.height) return false;
        const std::uint16_t other = ids.at(u, v);
        if (other == id || other >= id_class.size()) return false;
        const TruthClass c = id_class[other];
        if (c == TruthClass::kNone || c == TruthClass::kFloor) return false;
        const std::uint16_t mm = depth->at(u, v);
        if (mm == 0 || mm > mean_mm - 250.0) return false;
        by_person = by_person || c == TruthClass::kPerson;
        return true;
      };
      constexpr int kBeyond = 2;
      for (int edge = 0; edge < 4; ++edge) {
        if (border[static_cast<std::size_t>(edge)]) continue;
        const bool vertical = edge == 0 || edge == 2;  // a left or right edge
        const int lo = vertical ? e.v0 : e.u0, hi = vertical ? e.v1 : e.u1;
        int n = 0, hits = 0;
        bool by_person = false;
        for (int s = lo; s <= hi; s += 2, ++n) {
          const int u = edge == 0 ? e.u0 - kBeyond : edge == 2 ? e.u1 + kBeyond : s;
          const int v = edge == 1 ? e.v0 - kBeyond : edge == 3 ? e.v1 + kBeyond : s;
          if (occluderAt(u, v, by_person)) ++hits;
        }
        if (n > 0 && hits * 3 >= n) {
          t.truncated[static_cast<std::size_t>(edge)] = true;
          t.occluded = true;
          t.behind_person = t.behind_person || by_person;
        }
      }
    }
    out.push_back(t);
  }
  return out;
}

std::vector<Box2D> SimDetector::trueBoxes(const sensor::Image<std::uint16_t>& ids,
                                          const std::vector<bool>& id_is_person, int min_pixels,
                                          int min_height_px) {
  std::vector<TruthClass> cls(id_is_person.size(), TruthClass::kNone);
  for (std::size_t i = 0; i < cls.size(); ++i)
    if (id_is_person[i]) cls[i] = TruthClass::kPerson;
  std::vector<Box2D> boxes;
  for (const TruthBox& t : truthBoxes(ids, nullptr, cls, min_pixels, min_height_px))
    boxes.push_back(t.box);
  return boxes;
}

void SimDetector::setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& ids,
                                 const sensor::Image<std::uint16_t>& depth_mm,
                                 const std::vector<TruthClass>& id_class) {
  history_.push_back({sequence, truthBoxes(ids, &depth_mm, id_class, params_.min_visible_pixels,
                                           params_.min_box_height_px)});
  while (history_.size() > static_cast<std::size_t>(params_.latency_frames) + 1)
    history_.pop_front();
}

void SimDetector::setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& ids,
                                 const std::vector<bool>& id_is_person) {
  std::vector<TruthClass> cls(id_is_person.size(), TruthClass::kNone);
  for (std::size_t i = 0; i < cls.size(); ++i)
    if (id_is_person[i]) cls[i] = TruthClass::kPerson;
  history_.push_back({sequence, truthBoxes(ids, nullptr, cls, params_.min_visible_pixels,
                                           params_.min_box_height_px)});
  while (history_.size() > static_cast<std::size_t>(params_.latency_frames) + 1)
    history_.pop_front();
}

std::vector<Detection> SimDetector::detect(const sensor::RgbdFrame& frame) {
  std::vector<Detection> out;
  const std::int64_t wanted = frame.sequence - params_.latency_frames;
  if (!deliversAt(frame.sequence)) return out;  // still busy with an earlier frame
  const int every = std::max(1, params_.detect_every_n_frames);
  const auto it = std::find_if(history_.begin(), history_.end(),
                               [&](const Truth& t) { return t.sequence == wanted; });
  if (it == history_.end()) return out;  // nothing seen yet (start-up latency)

  const SimDetectorParams& P = params_;
  util::Rng rng(util::deriveSeed(P.seed, static_cast<std::uint64_t>(wanted), 7));
  const float W = static_cast<float>(frame.intrinsics.width - 1);
  const float H = static_cast<float>(frame.intrinsics.height - 1);
  auto clampBox = [&](Box2D b) {
    if (b.u0 > b.u1) std::swap(b.u0, b.u1);
    if (b.v0 > b.v1) std::swap(b.v0, b.v1);
    b.u0 = std::clamp(b.u0, 0.0f, W);
    b.u1 = std::clamp(b.u1, 0.0f, W);
    b.v0 = std::clamp(b.v0, 0.0f, H);
    b.v1 = std::clamp(b.v1, 0.0f, H);
    return b;
  };
  // Each edge: white jitter (constant plus a share of the box's size, more on
  // a cut edge) and, in the realistic profile, an error that persists.
  auto jittered = [&](const TruthBox& t, const std::array<double, 4>* persistent) {
    const double size[4] = {t.box.width(), t.box.height(), t.box.width(), t.box.height()};
    float e[4] = {t.box.u0, t.box.v0, t.box.u1, t.box.v1};
    for (int k = 0; k < 4; ++k) {
      double sigma = P.edge_jitter_px + P.edge_jitter_fraction * size[k];
      if (t.truncated[static_cast<std::size_t>(k)]) sigma *= P.truncated_jitter_gain;
      double d = rng.normal(0.0, sigma);
      if (persistent)
        d += (*persistent)[static_cast<std::size_t>(k)] * size[k] *
             (k % 2 == 0 ? 1.0 : P.persistent_v_share);
      e[k] += static_cast<float>(d);
    }
    return clampBox({e[0], e[1], e[2], e[3]});
  };
  const double rho = std::exp(-every / std::max(1e-3, P.persistent_frames));
  for (const TruthBox& t : it->boxes) {
    if (t.cls == TruthClass::kPerson) {
      std::array<double, 4>* persistent = nullptr;
      if (P.persistent_fraction > 0) {
        auto [pos, fresh] = persistent_.try_emplace(t.id);
        for (double& x : pos->second)
          x = fresh ? rng.normal(0.0, P.persistent_fraction)
                    : rho * x + std::sqrt(1 - rho * rho) * rng.normal(0.0, P.persistent_fraction);
        persistent = &pos->second;
      }
      double miss = P.miss_rate;
      if (t.at_border) miss += P.border_miss_rate;
      if (t.occluded) miss += t.behind_person ? P.behind_person_miss_rate : P.occluded_miss_rate;
      if (t.box.height() < P.small_box_px) miss += P.small_miss_rate;
      if (rng.uniform() < miss) continue;
      out.push_back({jittered(t, persistent), kClassPerson,
                     static_cast<float>(rng.uniform(0.6, 0.95)), wanted});
    } else if (t.cls == TruthClass::kLookalike && P.lookalike_start_rate > 0) {
      // A false person on a person-like structure: once it starts, it stays
      // for a streak of runs (the same view fools the detector again).
      int& left = lookalike_left_[t.id];
      if (left <= 0 && rng.uniform() < P.lookalike_start_rate)
        left = 1 + static_cast<int>(-std::log(1.0 - rng.uniform()) *
                                    std::max(0.0, P.lookalike_mean_frames - 1.0));
      if (left <= 0 || t.box.width() < 8) continue;
      --left;
      TruthBox fake = t;
      const float h = t.box.width() * static_cast<float>(rng.uniform(2.6, 3.6));
      fake.box.v0 = std::max(t.box.v0, t.box.v1 - h);
      out.push_back({jittered(fake, nullptr), kClassPerson,
                     static_cast<float>(rng.uniform(0.4, 0.7)), wanted});
    }
  }
  const int false_boxes = rng.poisson(P.false_positives_per_frame);
  for (int k = 0; k < false_boxes; ++k) {
    const float h = static_cast<float>(rng.uniform(30, 0.8 * H));
    const float w = h / static_cast<float>(rng.uniform(1.5, 3.5));
    const float u = static_cast<float>(rng.uniform(0, W - w)),
                v = static_cast<float>(rng.uniform(0, H - h));
    out.push_back({clampBox({u, v, u + w, v + h}), kClassPerson,
                   static_cast<float>(rng.uniform(0.3, 0.6)), wanted});
  }
  return out;
}

}  // namespace sf::perception
