#pragma once
// SimDetector: the simulated stand-in for an RGB person detector (NanoDet in the
// paper). It reads boxes off the simulator's ground-truth instance mask and
// degrades them with a documented noise model (docs/perception.md): box edges
// jittered, detections missed, false boxes added, latency. It is not a neural
// network and says so in its name.
//
// Two profiles share the model. The basic one (the scenario's `detector_noise`)
// jitters every box edge by a constant, misses at a constant rate and adds
// boxes anywhere. The realistic one (realisticSimDetectorParams(), calibrated
// so that `bench tracking` gives the paper's NanoDet + KF figures) adds what a
// real detector does wrong: jitter that grows with the box (and so with
// nearness) and on edges cut by an occluder or the image border, errors that
// persist over frames, misses of truncated and small people and of people
// behind other people, false people on person-like structures (pillars) that
// persist for a while, and a detector slower than the camera.

#include "planner_core/perception/detection.hpp"
#include "planner_core/sensor/image.hpp"

#include <array>
#include <cstdint>
#include <deque>
#include <map>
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

  // The realistic profile's terms; all off (0) in the basic profile.
  int detect_every_n_frames =
      1;  ///< the detector runs on every n-th frame (slower than the camera)
  double edge_jitter_fraction = 0.0;   ///< white jitter per edge, fraction of the box's size
  double persistent_fraction = 0.0;    ///< sigma of an edge error that persists, fraction of size
  double persistent_v_share = 1.0;     ///< its share on the top and bottom edges
  double persistent_frames = 10.0;     ///< correlation time of that error, frames
  double truncated_jitter_gain = 1.0;  ///< jitter multiplier on an edge cut by occluder or border
  double border_miss_rate = 0.0;       ///< extra miss probability of a box cut by the image border
  double occluded_miss_rate = 0.0;     ///< extra miss probability of a box cut by a nearer object
  double behind_person_miss_rate = 0.0;  ///< extra miss probability when that object is a person
  double small_box_px = 0.0;             ///< boxes shorter than this are missed more ...
  double small_miss_rate = 0.0;          ///< ... with this extra probability
  double lookalike_start_rate = 0.0;   ///< per detector run, chance a visible lookalike turns false
  double lookalike_mean_frames = 1.0;  ///< mean length of such a false streak, detector runs
};

/// The realistic profile (docs/perception.md gives its terms and calibration).
SimDetectorParams realisticSimDetectorParams(std::uint64_t seed);

/// What the simulator knows an instance id to be.
enum class TruthClass : std::uint8_t {
  kNone,       ///< nothing, or not known
  kFloor,      ///< never an occluder of a person's feet
  kStructure,  ///< walls, boxes: occlude, never taken for a person
  kLookalike,  ///< person-like structures (pillars): occlude, sometimes taken for a person
  kPerson,
};

class SimDetector final : public Detector {
 public:
  explicit SimDetector(const SimDetectorParams& params);

  /// The ground truth of frame `sequence`: its instance mask, its depth image
  /// (to tell what occludes whom) and what each id is. Call before detect()
  /// for that frame.
  void setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& instance_ids,
                      const sensor::Image<std::uint16_t>& depth_mm,
                      const std::vector<TruthClass>& id_class);
  /// As above with people only known (no occluders, no lookalikes).
  void setGroundTruth(std::int64_t sequence, const sensor::Image<std::uint16_t>& instance_ids,
                      const std::vector<bool>& id_is_person);

  std::vector<Detection> detect(const sensor::RgbdFrame& frame) override;
  std::string_view name() const override { return "SimDetector"; }
  const SimDetectorParams& params() const { return params_; }
  /// Whether detect() for frame `sequence` reports a detector run (a detector
  /// slower than the camera returns nothing in between).
  bool deliversAt(std::int64_t sequence) const {
    const int every = params_.detect_every_n_frames > 1 ? params_.detect_every_n_frames : 1;
    return (sequence - params_.latency_frames) % every == 0;
  }

  /// Noise-free boxes of the visible people in a mask (exposed for tests).
  static std::vector<Box2D> trueBoxes(const sensor::Image<std::uint16_t>& instance_ids,
                                      const std::vector<bool>& id_is_person, int min_pixels,
                                      int min_height_px);

  /// A visible object of one frame's truth (exposed for tests).
  struct TruthBox {
    std::uint16_t id = 0;
    TruthClass cls = TruthClass::kNone;
    Box2D box;
    int pixels = 0;
    std::array<bool, 4> truncated{};  ///< edges u0, v0, u1, v1 cut by the border or an occluder
    bool at_border = false;           ///< an edge lies on the image border
    bool occluded = false;            ///< an edge is cut by a nearer object
    bool behind_person = false;       ///< ... and that object is a person
  };
  /// The visible people and lookalikes of a mask, with what cuts their boxes.
  static std::vector<TruthBox> truthBoxes(const sensor::Image<std::uint16_t>& instance_ids,
                                          const sensor::Image<std::uint16_t>* depth_mm,
                                          const std::vector<TruthClass>& id_class, int min_pixels,
                                          int min_height_px);

 private:
  struct Truth {
    std::int64_t sequence;
    std::vector<TruthBox> boxes;
  };
  SimDetectorParams params_;
  std::deque<Truth> history_;
  std::map<std::uint16_t, std::array<double, 4>> persistent_;  ///< per person id, edge errors
  std::map<std::uint16_t, int> lookalike_left_;  ///< per lookalike id, detector runs still false
};

}  // namespace sf::perception
