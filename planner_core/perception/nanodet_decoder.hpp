#pragma once
// Decoding of NanoDet-Plus output (RangiLyu 2021): one row per centre prior over
// the strides' grids, holding per-class scores and, for each box side, a
// discrete distribution over reg_max + 1 distances (Generalized Focal Loss
// heads); the side's distance is the distribution's expectation times the
// stride. Then class filtering and non-maximum suppression. Pure functions, so
// they are tested on synthetic tensors with known answers.

#include "planner_core/perception/detection.hpp"

#include <vector>

namespace sf::perception {

struct NanoDetParams {
  int input_width = 416;  ///< network input, pixels
  int input_height = 416;
  std::vector<int> strides = {8, 16, 32, 64};
  int reg_max = 7;                 ///< distribution bins per side: reg_max + 1
  int num_classes = 80;            ///< COCO
  bool scores_are_logits = false;  ///< the official ONNX export already applies the sigmoid
  float score_threshold = 0.35f;
  float nms_iou = 0.6f;
  std::vector<int> keep_classes = {kClassPerson};  ///< empty keeps every class
  /// Per-channel normalization of the BGR input: (x - mean) / std.
  float mean_bgr[3] = {103.53f, 116.28f, 123.675f};
  float std_bgr[3] = {57.375f, 57.12f, 58.395f};

  int priors() const;  ///< rows the output must have
  int rowLength() const { return num_classes + 4 * (reg_max + 1); }
};

/// Boxes in network-input pixels, before NMS, for rows x rowLength() scores.
std::vector<Detection> decodeNanoDet(const float* output, int rows, int cols,
                                     const NanoDetParams& params);

/// Greedy non-maximum suppression per class: keeps the best box and drops
/// others of its class that overlap it by more than `iou_threshold`.
std::vector<Detection> nonMaximumSuppression(std::vector<Detection> dets, float iou_threshold);

}  // namespace sf::perception
