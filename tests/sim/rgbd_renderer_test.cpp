#include "sim/rgbd_renderer.hpp"

#include "planner_core/geometry/pose.hpp"
#include "planner_core/util/rng.hpp"
#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace sf::sim {
namespace {

CameraParams camera640() {
  return CameraParams{};
}

DepthNoiseParams noNoise() {
  DepthNoiseParams n;
  n.enabled = false;
  return n;
}

// A 40 m x 40 m wall facing the camera at x = distance (camera at origin looking along +x).
std::vector<Face> wallAt(double distance_m) {
  std::vector<Face> faces;
  const geometry::Aabb box{Eigen::Vector3d(distance_m, -20, -20),
                           Eigen::Vector3d(distance_m + 0.5, 20, 20)};
  std::array<Eigen::Vector3d, 8> c;
  for (int i = 0; i < 8; ++i) {
    const bool xhi = (i % 4 == 1 || i % 4 == 2), yhi = (i % 4 >= 2);
    c[i] = Eigen::Vector3d(xhi ? box.max.x() : box.min.x(), yhi ? box.max.y() : box.min.y(),
                           i >= 4 ? box.max.z() : box.min.z());
  }
  appendBoxFaces(c, 7, {200, 200, 200}, faces);
  return faces;
}

const Eigen::Isometry3d kLookAlongX = geometry::forwardCameraPose(Eigen::Vector3d::Zero(), 0.0);

TEST(RgbdRenderer, WallAtKnownDistanceWithoutNoise) {
  RgbdRenderer r(camera640(), noNoise());
  RenderOutput out;
  for (double d : {0.5, 1.234, 3.0, 5.9}) {
    const auto faces = wallAt(d);
    r.render(faces, kLookAlongX, 1, out);
    const auto expected = static_cast<std::uint16_t>(std::lround(d * 1000));
    for (std::size_t p = 0; p < out.depth_mm.data.size(); ++p) {
      ASSERT_EQ(out.depth_mm.data[p], expected) << "pixel " << p << " at " << d << " m";
      ASSERT_EQ(out.object_id.data[p], 7);
    }
    EXPECT_EQ(out.valid_pixels, out.depth_mm.data.size());
  }
}

TEST(RgbdRenderer, OutOfRangeIsInvalidButStillOccludes) {
  RgbdRenderer r(camera640(), noNoise());
  RenderOutput out;
  for (double d : {0.1, 6.5}) {
    r.render(wallAt(d), kLookAlongX, 1, out);
    EXPECT_EQ(out.valid_pixels, 0u) << d;
    EXPECT_EQ(out.object_id.data[1000], 7) << "the wall is still what the pixel sees";
  }
}

TEST(RgbdRenderer, NoiseStatisticsMatchTheModel) {
  const DepthNoiseParams noise;  // sigma = 0.0042 z^2, 1 % invalid
  RgbdRenderer r(camera640(), noise);
  RenderOutput out;
  for (double d : {2.0, 3.0, 5.0}) {
    r.render(wallAt(d), kLookAlongX, 42, out);
    const double sigma = noise.sigma_coeff_per_m * d * d;
    double sum = 0, sum2 = 0;
    std::size_t n = 0, invalid = 0, within1 = 0;
    for (auto mm : out.depth_mm.data) {
      if (mm == 0) {
        ++invalid;
        continue;
      }
      const double e = mm / 1000.0 - d;
      sum += e;
      sum2 += e * e;
      within1 += std::abs(e) <= sigma;
      ++n;
    }
    const double total = static_cast<double>(out.depth_mm.data.size());
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    // Standard errors: mean sigma/sqrt(n) ~ 0.2 mm at 5 m; sd sigma/sqrt(2n) ~ 0.13 %.
    EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(static_cast<double>(n))) << d;
    const double sd_model = std::sqrt(sigma * sigma + 1e-6 / 12.0);  // plus 1 mm quantization
    EXPECT_NEAR(sd / sd_model, 1.0, 0.01) << d;
    // It is Gaussian: the share within one sigma, where |error| <= sigma on the 1 mm
    // grid means |error| < floor(sigma_mm) + 0.5 mm before rounding.
    const double edge = (std::floor(sigma * 1000) + 0.5) / (sigma * 1000);
    EXPECT_NEAR(within1 / static_cast<double>(n), std::erf(edge / std::sqrt(2.0)), 0.003) << d;
    EXPECT_NEAR(invalid / total, noise.invalid_fraction, 0.001) << d;
  }
}

TEST(RgbdRenderer, SameSeedSameImageOtherSeedOtherNoise) {
  RgbdRenderer r(camera640(), DepthNoiseParams{});
  RenderOutput a, b, c;
  const auto faces = wallAt(3.0);
  r.render(faces, kLookAlongX, 5, a);
  r.render(faces, kLookAlongX, 5, b);
  r.render(faces, kLookAlongX, 6, c);
  EXPECT_EQ(a.depth_mm.data, b.depth_mm.data);
  EXPECT_EQ(a.rgb.data, b.rgb.data);
  EXPECT_NE(a.depth_mm.data, c.depth_mm.data);
}

TEST(RgbdRenderer, QuantileTableIsAStandardNormal) {
  const float* t = util::normalQuantileTable();
  double sum = 0, sum2 = 0;
  for (int k = 0; k < 65536; ++k) {
    sum += t[k];
    sum2 += double(t[k]) * t[k];
    if (k > 0) {
      ASSERT_LE(t[k - 1], t[k]);
    }
  }
  EXPECT_NEAR(sum / 65536, 0.0, 1e-9);
  EXPECT_NEAR(sum2 / 65536, 1.0, 1e-3);
  EXPECT_NEAR(t[32768 + 22368], 1.0, 1e-3);  // Phi(1) = 0.841345 -> index 55136
}

// Independent answer: cast each pixel's ray against the boxes (slab method) and
// take the nearest hit's depth along the optical axis.
struct RayHit {
  double z = std::numeric_limits<double>::infinity();
  std::uint16_t id = 0;
};

double rayYawBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const geometry::YawBox& b) {
  const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
  const Eigen::Vector3d ol(c * (o.x() - b.center_xy.x()) + s * (o.y() - b.center_xy.y()),
                           -s * (o.x() - b.center_xy.x()) + c * (o.y() - b.center_xy.y()), o.z());
  const Eigen::Vector3d dl(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  const Eigen::Vector3d lo(-b.length_m / 2, -b.width_m / 2, b.z_min_m),
      hi(b.length_m / 2, b.width_m / 2, b.z_max_m);
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dl[i]) < 1e-15) {
      if (ol[i] < lo[i] || ol[i] > hi[i]) return -1;
      continue;
    }
    double ta = (lo[i] - ol[i]) / dl[i], tb = (hi[i] - ol[i]) / dl[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 ? t0 : -1;
}

TEST(RgbdRenderer, AgreesWithAnIndependentRayCasterInSceneII) {
  Scenario s = loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/scene2.json");
  s.depth_noise.enabled = false;
  s.pose_noise.position_sigma_m = 0.0;
  World world(s, 1);
  util::Rng rng(99);
  const auto& K =
      sensor::PinholeIntrinsics::fromFov(640, 480, geometry::deg2rad(87), geometry::deg2rad(58));
  for (int trial = 0; trial < 6; ++trial) {
    QuadState q;
    q.position_m = Eigen::Vector3d(rng.uniform(1, 15), rng.uniform(-4, 4), rng.uniform(0.5, 2.5));
    q.yaw_rad = rng.uniform(-3.14, 3.14);
    world.setUav(q);
    world.setTime(rng.uniform(0, 30));
    const CameraCapture cap = world.captureFrame();
    const Eigen::Isometry3d T = cap.T_world_camera_true;

    // Boxes in id order: floor, statics, people (as the world numbers them).
    std::vector<geometry::YawBox> boxes;
    auto fromAabb = [](const geometry::Aabb& a) {
      return geometry::YawBox{a.center().head<2>(), 0.0,       a.size().x(),
                              a.size().y(),         a.min.z(), a.max.z()};
    };
    boxes.push_back(fromAabb(s.floor));
    for (const auto& o : s.statics) boxes.push_back(fromAabb(o.box));
    for (const auto& p : world.people()) boxes.push_back(p.body);

    std::size_t agree = 0, total = 0, id_agree = 0;
    for (int v = 0; v < K.height; v += 3) {
      for (int u = 0; u < K.width; u += 3) {
        const Eigen::Vector3d d_cam((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
        const Eigen::Vector3d d = T.linear() * d_cam;
        RayHit hit;
        for (std::size_t b = 0; b < boxes.size(); ++b) {
          const double t = rayYawBox(T.translation(), d, boxes[b]);
          if (t > 0 && t < hit.z) hit = {t, static_cast<std::uint16_t>(b + 1)};
        }
        ++total;
        const std::uint16_t got = cap.frame.depth_mm.at(u, v);
        std::uint16_t want = 0;
        if (hit.z >= 0.2 && hit.z <= 6.0)
          want = static_cast<std::uint16_t>(std::lround(hit.z * 1000));
        agree += std::abs(int(got) - int(want)) <= 1;
        id_agree += cap.object_id.at(u, v) == hit.id;
      }
    }
    // Only pixels exactly on an edge between two objects may differ.
    EXPECT_GT(agree / double(total), 0.995) << "trial " << trial;
    EXPECT_GT(id_agree / double(total), 0.995) << "trial " << trial;
  }
}

}  // namespace
}  // namespace sf::sim
