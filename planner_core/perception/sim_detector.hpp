#pragma once
// SimDetector: the simulated stand-in for an RGB person detector (NanoDet in the
// paper). It reads boxes off the simulator's ground-truth instance mask and
// degrades them with a documented noise model: box edges jittered, detections
// missed, false boxes added, and one frame (configurable) of latency. It is
// not a neural network and says so in its name.

#include "planner_core/perception/detection.hpp"
#include "planner_core/sensor/image.hpp"

#include <cstdint>
#include <deque>
#include <vector>

namespace sf::perception {

struct SimDetectorParams {
  double edge_jitter_px = 3.0;  ///< sigma of each box edge, pixels
  double miss_rate = 0.05;      ///< probability a visible person is not reported, [0, 1]
  double false_positives_per_frame = 0.02;  ///< Poisson mean of spurious person boxes
  int latency_frames = 1;                   ///< boxes describe the frame this many frames back
  int min_visible_pixels = 150;  ///< fewer visible pixels: too small or occluded to detect
  int min_box_height_px = 16;    ///< shorter boxes are not detected
  std::uint64_t seed = 1;        ///< fixes every random choice with the frame sequence
};

class SimDetector final : public Detector {
 public:
  explicit SimDetector(const SimDetectorParams& params);

  /// The ground truth of frame `sequence`: its instance mask and, for each id in
  /// it, whether that object is a person. Call before detect() for that frame.
  void setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& instance_ids,
                      const std::vector<bool>& id_is_person);

  std::vector<Detection> detect(const sensor::RgbdFrame& frame) override;
  std::string_view name() const override { return "SimDetector"; }

  /// Noise-free boxes of the visible people in a mask (exposed for tests).
  static std::vector<Box2D> trueBoxes(const sensor::Image<std::uint16_t>& instance_ids,
                                      const std::vector<bool>& id_is_person, int min_pixels,
                                      int min_height_px);

 private:
  struct Truth {
    std::int64_t sequence;
    std::vector<Box2D> boxes;
  };
  SimDetectorParams params_;
  std::deque<Truth> history_;
};

}  // namespace sf::perception
