#include "planner_core/perception/nanodet_decoder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sf::perception {

int NanoDetParams::priors() const {
  int n = 0;
  for (int s : strides) n += ((input_width + s - 1) / s) * ((input_height + s - 1) / s);
  return n;
}

std::vector<Detection> decodeNanoDet(const float* output, int rows, int cols,
                                     const NanoDetParams& p) {
  if (rows != p.priors() || cols != p.rowLength())
    throw std::invalid_argument(
        "NanoDet output is " + std::to_string(rows) + "x" + std::to_string(cols) + ", expected " +
        std::to_string(p.priors()) + "x" + std::to_string(p.rowLength()) + " for a " +
        std::to_string(p.input_width) + "x" + std::to_string(p.input_height) + " input");
  std::vector<Detection> out;
  const int bins = p.reg_max + 1;
  std::vector<float> prob(static_cast<std::size_t>(bins));
  int row = 0;
  for (int stride : p.strides) {
    const int fw = (p.input_width + stride - 1) / stride,
              fh = (p.input_height + stride - 1) / stride;
    for (int y = 0; y < fh; ++y) {
      for (int x = 0; x < fw; ++x, ++row) {
        const float* r = output + static_cast<std::size_t>(row) * cols;
        int best = -1;
        float best_score = p.score_threshold;
        for (int c = 0; c < p.num_classes; ++c) {
          if (!p.keep_classes.empty() &&
              std::find(p.keep_classes.begin(), p.keep_classes.end(), c) == p.keep_classes.end())
            continue;
          const float s = p.scores_are_logits ? 1.0f / (1.0f + std::exp(-r[c])) : r[c];
          if (s > best_score) {
            best_score = s;
            best = c;
          }
        }
        if (best < 0) continue;
        // Expected distance of each side (left, top, right, bottom) under its softmax.
        float dist[4];
        for (int side = 0; side < 4; ++side) {
          const float* logits = r + p.num_classes + side * bins;
          const float m = *std::max_element(logits, logits + bins);
          float sum = 0.0f, expect = 0.0f;
          for (int b = 0; b < bins; ++b) {
            prob[static_cast<std::size_t>(b)] = std::exp(logits[b] - m);
            sum += prob[static_cast<std::size_t>(b)];
          }
          for (int b = 0; b < bins; ++b) expect += b * prob[static_cast<std::size_t>(b)];
          dist[side] = expect / sum * static_cast<float>(stride);
        }
        const float cx = static_cast<float>(x * stride), cy = static_cast<float>(y * stride);
        Detection d;
        d.box = {std::max(0.0f, cx - dist[0]), std::max(0.0f, cy - dist[1]),
                 std::min(static_cast<float>(p.input_width), cx + dist[2]),
                 std::min(static_cast<float>(p.input_height), cy + dist[3])};
        d.class_id = best;
        d.score = best_score;
        out.push_back(d);
      }
    }
  }
  return out;
}

std::vector<Detection> nonMaximumSuppression(std::vector<Detection> dets, float iou_threshold) {
  std::stable_sort(dets.begin(), dets.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  std::vector<Detection> kept;
  for (const Detection& d : dets) {
    bool suppressed = false;
    for (const Detection& k : kept)
      if (k.class_id == d.class_id && iou(k.box, d.box) > iou_threshold) {
        suppressed = true;
        break;
      }
    if (!suppressed) kept.push_back(d);
  }
  return kept;
}

}  // namespace sf::perception
