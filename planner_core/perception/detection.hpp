#pragma once
// 2D detections and the Detector interface every detector implements.

#include "planner_core/sensor/rgbd_frame.hpp"

#include <algorithm>
#include <cstdint>
#include <string_view>
#include <vector>

namespace sf::perception {

/// COCO class ids, as NanoDet and most YOLO-style models use them.
constexpr int kClassPerson = 0;
/// A detector that finds obstacles without knowing what they are (U-depth).
constexpr int kClassUnknown = -1;

/// An image-space box, pixels, u0 <= u1 and v0 <= v1 (inclusive pixel bounds
/// are floor(u0)..ceil(u1)).
struct Box2D {
  float u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  float width() const { return u1 - u0; }
  float height() const { return v1 - v0; }
  float area() const { return width() * height(); }
};

/// Intersection over union of two boxes.
inline float iou(const Box2D& a, const Box2D& b) {
  const float w = std::min(a.u1, b.u1) - std::max(a.u0, b.u0);
  const float h = std::min(a.v1, b.v1) - std::max(a.v0, b.v0);
  if (w <= 0 || h <= 0) return 0.0f;
  const float inter = w * h;
  return inter / (a.area() + b.area() - inter);
}

struct Detection {
  Box2D box;
  int class_id = kClassUnknown;
  float score = 0.0f;
  std::int64_t frame_sequence = 0;  ///< the frame the box describes (may lag the newest)
};

class Detector {
 public:
  virtual ~Detector() = default;
  /// Boxes for `frame`. A detector with latency returns boxes of an earlier
  /// frame and says which in Detection::frame_sequence.
  virtual std::vector<Detection> detect(const sensor::RgbdFrame& frame) = 0;
  virtual std::string_view name() const = 0;
};

}  // namespace sf::perception
