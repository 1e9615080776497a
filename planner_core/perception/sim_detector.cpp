#include "planner_core/perception/sim_detector.hpp"

#include "planner_core/util/rng.hpp"

#include <algorithm>
#include <limits>

namespace sf::perception {

SimDetector::SimDetector(const SimDetectorParams& params) : params_(params) {}

std::vector<Box2D> SimDetector::trueBoxes(const sensor::Image<std::uint16_t>& ids,
                                          const std::vector<bool>& id_is_person, int min_pixels,
                                          int min_height_px) {
  struct Extent {
    int u0 = std::numeric_limits<int>::max(), v0 = std::numeric_limits<int>::max(), u1 = -1,
        v1 = -1;
    int count = 0;
  };
  std::vector<Extent> ext(id_is_person.size());
  for (int v = 0; v < ids.height; ++v) {
    const std::uint16_t* row = ids.data.data() + static_cast<std::size_t>(v) * ids.width;
    for (int u = 0; u < ids.width; ++u) {
      const std::uint16_t id = row[u];
      if (id >= id_is_person.size() || !id_is_person[id]) continue;
      Extent& e = ext[id];
      e.u0 = std::min(e.u0, u);
      e.u1 = std::max(e.u1, u);
      e.v0 = std::min(e.v0, v);
      e.v1 = std::max(e.v1, v);
      ++e.count;
    }
  }
  std::vector<Box2D> boxes;
  for (const Extent& e : ext) {
    if (e.count < min_pixels || e.v1 - e.v0 + 1 < min_height_px) continue;
    boxes.push_back({static_cast<float>(e.u0), static_cast<float>(e.v0), static_cast<float>(e.u1),
                     static_cast<float>(e.v1)});
  }
  return boxes;
}

void SimDetector::setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& ids,
                                 const std::vector<bool>& id_is_person) {
  history_.push_back({sequence, trueBoxes(ids, id_is_person, params_.min_visible_pixels,
                                          params_.min_box_height_px)});
  while (history_.size() > static_cast<std::size_t>(params_.latency_frames) + 1)
    history_.pop_front();
}

std::vector<Detection> SimDetector::detect(const sensor::RgbdFrame& frame) {
  std::vector<Detection> out;
  const std::int64_t wanted = frame.sequence - params_.latency_frames;
  const auto it = std::find_if(history_.begin(), history_.end(),
                               [&](const Truth& t) { return t.sequence == wanted; });
  if (it == history_.end()) return out;  // nothing seen yet (start-up latency)

  util::Rng rng(util::deriveSeed(params_.seed, static_cast<std::uint64_t>(wanted), 7));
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
  for (const Box2D& truth : it->boxes) {
    if (rng.uniform() < params_.miss_rate) continue;
    const auto j = [&] { return static_cast<float>(rng.normal(0.0, params_.edge_jitter_px)); };
    Box2D b{truth.u0 + j(), truth.v0 + j(), truth.u1 + j(), truth.v1 + j()};
    out.push_back({clampBox(b), kClassPerson, static_cast<float>(rng.uniform(0.6, 0.95)), wanted});
  }
  const int false_boxes = rng.poisson(params_.false_positives_per_frame);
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
