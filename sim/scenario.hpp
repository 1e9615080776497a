#pragma once
// A scenario: the static world, the people walking in it, where the UAV starts,
// the geofence, and the sensor and noise settings. Loaded from JSON
// (docs/scenario-format.md); every setting not in the file keeps the default
// given here, which are the common settings of docs/benchmarks.md.

#include "planner_core/geometry/box.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace sf::sim {

/// What a rendered pixel or a ground-truth object is.
enum class ObjectClass : std::uint8_t { kNone = 0, kFloor, kWall, kPillar, kBox, kPerson };
const char* to_string(ObjectClass c);
std::optional<ObjectClass> objectClassFromString(std::string_view name);

struct StaticObject {
  std::string name;
  ObjectClass cls = ObjectClass::kWall;  ///< kWall, kPillar or kBox
  geometry::Aabb box;
};

struct Landmark {
  std::string name;  ///< e.g. "end_of_corridor"; what users say to the drone
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  std::string description;
};

enum class PathMode {
  kBackAndForth,  ///< walk the waypoints to the last one, then back to the first, repeat
  kLoop,          ///< walk the waypoints and from the last straight back to the first
};

/// A pedestrian's body: a box standing on the floor, `width_m` across the walking
/// direction and `depth_m` along it.
struct BodyParams {
  double width_m = 0.5;
  double depth_m = 0.3;
  double height_m = 1.75;
};

/// Where the bodies of people without a body of their own are drawn from
/// (uniformly, per person, by the world's seed): adult breadth across the
/// shoulders and arms, chest depth, standing height.
struct BodyRanges {
  double width_min_m = 0.42, width_max_m = 0.60;
  double depth_min_m = 0.22, depth_max_m = 0.34;
  double height_min_m = 1.55, height_max_m = 1.95;
};

struct PersonSpec {
  std::string name;
  std::vector<Eigen::Vector2d> waypoints_m;  ///< on the floor, at least 2
  PathMode mode = PathMode::kBackAndForth;
  double speed_mps = 1.0;  ///< constant walking speed, >= 0
  double phase = 0.0;      ///< where on its cycle the person is at t = 0, fraction in [0, 1)
  /// Standing still this long at each turn (both ends of back_and_forth, the
  /// first waypoint of a loop): a person who stops in the way, then goes back.
  double pause_s = 0.0;
  /// People sharing a group walk in step: a seed's variation shifts them all by
  /// the same time (a group abreast, two who cross at once). Empty: alone.
  std::string group;
  std::optional<BodyParams> body;  ///< unset: the scenario's body, else drawn from body_ranges
};

struct VehicleParams {
  double radius_m = 0.20;           ///< collision sphere
  double max_speed_mps = 1.5;       ///< per-axis-free norm limit
  double max_accel_mps2 = 3.0;      ///< norm limit
  double max_yaw_rate_radps = 2.0;  ///< heading change limit
};

struct UavStart {
  Eigen::Vector3d position_m = Eigen::Vector3d(0.0, 0.0, 1.2);
  double yaw_rad = 0.0;
};

struct CameraParams {
  int width_px = 640;
  int height_px = 480;
  double hfov_deg = 87.0;
  double vfov_deg = 58.0;
  double rate_hz = 30.0;
  double min_range_m = 0.2;  ///< closer returns are invalid (0)
  double max_range_m = 6.0;  ///< farther returns are invalid (0)
};

/// D435i-like stereo depth noise: z + N(0, (sigma_coeff * z^2)^2), a fraction of
/// valid pixels dropped to 0, quantized to `quantization_m`.
struct DepthNoiseParams {
  bool enabled = true;
  double sigma_coeff_per_m =
      0.0042;  ///< sigma(z) = coeff * z^2, metres (subpixel 0.08, baseline 50 mm, f 383 px)
  double invalid_fraction = 0.01;  ///< in [0, 1)
  double quantization_m = 0.001;   ///< depth image unit; fixed at 1 mm by the 16-bit format
};

/// Noise of `SimDetector` (the simulated stand-in for an RGB detector).
struct DetectorNoiseParams {
  double edge_jitter_px = 3.0;              ///< sigma of each box edge
  double miss_rate = 0.05;                  ///< fraction of true detections dropped per frame
  double false_positives_per_frame = 0.02;  ///< mean count of spurious boxes
  int latency_frames = 1;                   ///< boxes describe the frame this many frames ago
};

/// The vehicle's own state estimate, as a visual-inertial odometry gives it
/// (docs/simulator.md): white noise on each reading, and an odometry frame that
/// drifts slowly from the world (position and heading random walks). Without
/// camera frames the estimate is dead reckoning: its velocity error walks off
/// fast, and the position error it integrates stays after the frames return.
/// The altitude (a downward rangefinder) has white noise only.
struct PoseNoiseParams {
  double position_sigma_m = 0.01;     ///< white, per axis, per reading
  double velocity_sigma_mps = 0.03;   ///< white, per axis, per reading
  double yaw_sigma_rad = 0.005;       ///< white, per reading
  double drift_m_per_sqrt_s = 0.005;  ///< position random walk in time, per horizontal axis
  double drift_m_per_sqrt_m = 0.03;   ///< position random walk per metre flown, per horizontal axis
  double yaw_drift_rad_per_sqrt_s = 0.002;
  double dead_reckoning_mps_per_sqrt_s =
      0.05;                 ///< velocity error walk without frames, per horizontal axis
  double recovery_s = 0.5;  ///< time constant of the velocity error once frames return
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source;      ///< file it was read from, for messages
  std::uint64_t seed = 1;  ///< default seed; commands may override
  geometry::Aabb floor;    ///< rendered slab whose top face is the floor z = 0
  std::vector<StaticObject> statics;
  std::vector<Landmark> landmarks;
  std::vector<PersonSpec> people;
  std::optional<BodyParams> body;  ///< every person's body unless their own is set
  BodyRanges body_ranges;          ///< otherwise drawn from these
  VehicleParams vehicle;
  UavStart start;
  std::optional<Eigen::Vector3d> goal_m;  ///< the benchmarks' default goal
  geometry::Aabb geofence;
  CameraParams camera;
  DepthNoiseParams depth_noise;
  DetectorNoiseParams detector_noise;
  PoseNoiseParams pose_noise;

  const Landmark* findLandmark(std::string_view name) const;
};

/// A scenario file that cannot be used: names the file, the field (a JSON
/// pointer such as `/people/0/speed_mps`) and the problem.
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, std::string field, std::string problem);
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_, field_, problem_;
};

/// Parses scenario JSON text; `source` names it in errors. Throws ScenarioError.
Scenario parseScenario(std::string_view json_text, const std::string& source);
/// Reads and parses a scenario file. Throws ScenarioError (also for I/O errors).
Scenario loadScenario(const std::string& path);

}  // namespace sf::sim
