#include "sim/rgbd_renderer.hpp"

#include "planner_core/geometry/pose.hpp"
#include "planner_core/util/rng.hpp"

#include <algorithm>
#include <cmath>

namespace sf::sim {

namespace {

constexpr float kNearClipM = 0.01f;  // geometry closer than this is clipped (it is invalid anyway)
constexpr std::array<std::uint8_t, 3> kSkyRgb = {176, 204, 232};

std::array<std::uint8_t, 3> shade(std::array<std::uint8_t, 3> base, const Eigen::Vector3f& n) {
  const Eigen::Vector3f light = Eigen::Vector3f(0.35f, 0.55f, 1.0f).normalized();
  const float k = 0.45f + 0.55f * std::max(0.0f, n.dot(light));
  std::array<std::uint8_t, 3> out;
  for (int i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::min(255.0f, base[i] * k));
  return out;
}

struct ClipVertex {
  float x, y, z;
};

// Sutherland–Hodgman against the plane z >= kNearClipM. Returns the count.
int clipNear(const ClipVertex* in, int n, ClipVertex* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const ClipVertex& a = in[i];
    const ClipVertex& b = in[(i + 1) % n];
    const bool a_in = a.z >= kNearClipM, b_in = b.z >= kNearClipM;
    if (a_in) out[m++] = a;
    if (a_in != b_in) {
      const float t = (kNearClipM - a.z) / (b.z - a.z);
      out[m++] = {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), kNearClipM};
    }
  }
  return m;
}

}  // namespace

void appendBoxFaces(const std::array<Eigen::Vector3d, 8>& c, std::uint16_t object_id,
                    std::array<std::uint8_t, 3> base_rgb, std::vector<Face>& faces) {
  static constexpr int kQuads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                       {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : kQuads) {
    Face f;
    for (int k = 0; k < 4; ++k) f.vertices[k] = c[q[k]].cast<float>();
    f.normal = (f.vertices[1] - f.vertices[0]).cross(f.vertices[3] - f.vertices[0]).normalized();
    f.object_id = object_id;
    f.rgb = shade(base_rgb, f.normal);
    faces.push_back(f);
  }
}

RgbdRenderer::RgbdRenderer(const CameraParams& camera, const DepthNoiseParams& noise)
    : camera_(camera),
      noise_(noise),
      intrinsics_(sensor::PinholeIntrinsics::fromFov(camera.width_px, camera.height_px,
                                                     geometry::deg2rad(camera.hfov_deg),
                                                     geometry::deg2rad(camera.vfov_deg))) {
  const std::size_t n = static_cast<std::size_t>(camera.width_px) * camera.height_px;
  inv_depth_.resize(n);
  face_index_.resize(n);
}

void RgbdRenderer::render(std::span<const Face> faces, const Eigen::Isometry3d& T_world_camera,
                          std::uint64_t noise_seed, RenderOutput& out) {
  rasterize(faces, T_world_camera);
  resolve(faces, noise_seed, out);
}

void RgbdRenderer::rasterize(std::span<const Face> faces, const Eigen::Isometry3d& T_world_camera) {
  std::fill(inv_depth_.begin(), inv_depth_.end(), 0.0f);
  std::fill(face_index_.begin(), face_index_.end(), -1);

  const int W = intrinsics_.width, H = intrinsics_.height;
  const float fx = static_cast<float>(intrinsics_.fx), fy = static_cast<float>(intrinsics_.fy);
  const float cx = static_cast<float>(intrinsics_.cx), cy = static_cast<float>(intrinsics_.cy);
  const Eigen::Matrix3f R_cw = T_world_camera.linear().transpose().cast<float>();
  const Eigen::Vector3f p_cam_w = T_world_camera.translation().cast<float>();

  for (std::size_t fi = 0; fi < faces.size(); ++fi) {
    const Face& face = faces[fi];
    // Back faces (and faces seen edge-on) never win the z-test of a closed box.
    if ((face.vertices[0] - p_cam_w).dot(face.normal) >= 0.0f) continue;

    ClipVertex cam[4], clipped[8];
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3f v = R_cw * (face.vertices[k] - p_cam_w);
      cam[k] = {v.x(), v.y(), v.z()};
    }
    const int n = clipNear(cam, 4, clipped);
    if (n < 3) continue;

    // On the face's plane n_c . X = c, with X = z * ((u - cx)/fx, (v - cy)/fy, 1):
    // 1/z = A u + B v + C, exactly.
    const Eigen::Vector3f nc = R_cw * face.normal;
    const float c = nc.x() * cam[0].x + nc.y() * cam[0].y + nc.z() * cam[0].z;  // < 0
    const float A = nc.x() / (fx * c), B = nc.y() / (fy * c);
    const float C = (nc.z() - nc.x() * cx / fx - nc.y() * cy / fy) / c;

    float pu[8], pv[8];
    float vmin = 1e30f, vmax = -1e30f;
    for (int k = 0; k < n; ++k) {
      pu[k] = fx * clipped[k].x / clipped[k].z + cx;
      pv[k] = fy * clipped[k].y / clipped[k].z + cy;
      vmin = std::min(vmin, pv[k]);
      vmax = std::max(vmax, pv[k]);
    }
    const int j0 = std::max(0, static_cast<int>(std::ceil(vmin)));
    const int j1 = std::min(H - 1, static_cast<int>(std::floor(vmax)));
    for (int j = j0; j <= j1; ++j) {
      const float y = static_cast<float>(j);
      float xl = 1e30f, xr = -1e30f;
      for (int k = 0; k < n; ++k) {
        const int k2 = (k + 1) % n;
        const float ya = pv[k], yb = pv[k2];
        if ((y < ya && y < yb) || (y > ya && y > yb) || ya == yb) continue;
        const float x = pu[k] + (y - ya) * (pu[k2] - pu[k]) / (yb - ya);
        xl = std::min(xl, x);
        xr = std::max(xr, x);
      }
      if (xl > xr) continue;
      const int i0 = std::max(0, static_cast<int>(std::ceil(xl)));
      const int i1 = std::min(W - 1, static_cast<int>(std::floor(xr)));
      if (i0 > i1) continue;
      float* zrow = inv_depth_.data() + static_cast<std::size_t>(j) * W;
      std::int32_t* frow = face_index_.data() + static_cast<std::size_t>(j) * W;
      const float row_base = B * y + C;
      const auto fidx = static_cast<std::int32_t>(fi);
      for (int i = i0; i <= i1; ++i) {
        const float iz = A * static_cast<float>(i) + row_base;
        if (iz > zrow[i]) {
          zrow[i] = iz;
          frow[i] = fidx;
        }
      }
    }
  }
}

void RgbdRenderer::resolve(std::span<const Face> faces, std::uint64_t noise_seed,
                           RenderOutput& out) const {
  const int W = intrinsics_.width, H = intrinsics_.height;
  if (out.depth_mm.width != W || out.depth_mm.height != H) {
    out.depth_mm = sensor::DepthImageMm(W, H);
    out.rgb = sensor::RgbImage(W, H, 3);
    out.object_id = sensor::Image<std::uint16_t>(W, H);
  }
  const float* normal = util::normalQuantileTable();
  const float min_z = static_cast<float>(camera_.min_range_m);
  const float max_z = static_cast<float>(camera_.max_range_m);
  const float sigma_coeff = noise_.enabled ? static_cast<float>(noise_.sigma_coeff_per_m) : 0.0f;
  // Pixel dropped when a 16-bit uniform falls below this.
  const auto invalid_below = static_cast<std::uint32_t>(
      noise_.enabled ? std::lround(noise_.invalid_fraction * 65536.0) : 0);

  util::Rng rng(noise_seed);
  std::uint64_t bits = 0;
  std::size_t valid = 0;
  const std::size_t n = static_cast<std::size_t>(W) * H;
  std::uint16_t* depth = out.depth_mm.data.data();
  std::uint8_t* rgb = out.rgb.data.data();
  std::uint16_t* ids = out.object_id.data.data();
  for (std::size_t p = 0; p < n; ++p) {
    // Two pixels per 64-bit draw, drawn for every pixel so the noise of a pixel
    // does not depend on what the rest of the image shows.
    if ((p & 1) == 0) bits = rng.next();
    const auto r = static_cast<std::uint32_t>((p & 1) ? bits >> 32 : bits);
    const std::int32_t f = face_index_[p];
    if (f < 0) {
      depth[p] = 0;
      ids[p] = 0;
      rgb[3 * p] = kSkyRgb[0];
      rgb[3 * p + 1] = kSkyRgb[1];
      rgb[3 * p + 2] = kSkyRgb[2];
      continue;
    }
    const Face& face = faces[static_cast<std::size_t>(f)];
    ids[p] = face.object_id;
    rgb[3 * p] = face.rgb[0];
    rgb[3 * p + 1] = face.rgb[1];
    rgb[3 * p + 2] = face.rgb[2];
    const float z = 1.0f / inv_depth_[p];
    std::uint16_t d = 0;
    if (z >= min_z && z <= max_z && (r >> 16) >= invalid_below) {
      const float noisy = z + sigma_coeff * z * z * normal[r & 0xFFFFu];
      const float mm = std::nearbyint(noisy * 1000.0f);
      d = static_cast<std::uint16_t>(std::clamp(mm, 1.0f, 65535.0f));
      ++valid;
    }
    depth[p] = d;
  }
  out.valid_pixels = valid;
}

}  // namespace sf::sim
