#pragma once
// The simulated RGB-D camera: rasterizes the world's boxes into a z-buffer
// (inverse depth is affine in pixel coordinates on each planar face, so it is
// interpolated exactly), then resolves depth with the D435i-like noise model,
// a flat-shaded RGB image and an instance mask of object ids.

#include "planner_core/sensor/camera.hpp"
#include "planner_core/sensor/image.hpp"
#include "sim/scenario.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace sf::sim {

/// One planar convex face of a box, in the world frame.
struct Face {
  std::array<Eigen::Vector3f, 4> vertices;  ///< counter-clockwise seen from outside
  Eigen::Vector3f normal;                   ///< outward, unit
  std::uint16_t object_id = 0;              ///< instance id (0 is reserved for "nothing")
  std::array<std::uint8_t, 3> rgb{};        ///< flat-shaded colour
};

/// Appends the six faces of the box with the given corners (bottom four
/// counter-clockwise from above, then the top four above them).
void appendBoxFaces(const std::array<Eigen::Vector3d, 8>& corners, std::uint16_t object_id,
                    std::array<std::uint8_t, 3> base_rgb, std::vector<Face>& faces);

/// What the camera produced for one frame, plus the simulator's ground truth.
struct RenderOutput {
  sensor::DepthImageMm depth_mm;           ///< noisy, quantized; 0 = invalid
  sensor::RgbImage rgb;                    ///< flat-shaded
  sensor::Image<std::uint16_t> object_id;  ///< instance mask; 0 = sky
  std::size_t valid_pixels = 0;            ///< non-zero depth pixels
};

class RgbdRenderer {
 public:
  RgbdRenderer(const CameraParams& camera, const DepthNoiseParams& noise);

  const sensor::PinholeIntrinsics& intrinsics() const { return intrinsics_; }

  /// Renders `faces` seen from `T_world_camera`; `noise_seed` fixes the noise.
  void render(std::span<const Face> faces, const Eigen::Isometry3d& T_world_camera,
              std::uint64_t noise_seed, RenderOutput& out);

 private:
  void rasterize(std::span<const Face> faces, const Eigen::Isometry3d& T_world_camera);
  void resolve(std::span<const Face> faces, std::uint64_t noise_seed, RenderOutput& out) const;

  CameraParams camera_;
  DepthNoiseParams noise_;
  sensor::PinholeIntrinsics intrinsics_;
  std::vector<float> inv_depth_;          ///< z-buffer of 1/z; 0 = empty
  std::vector<std::int32_t> face_index_;  ///< winning face per pixel, -1 = none
};

}  // namespace sf::sim
