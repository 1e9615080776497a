#include "planner_core/perception/udepth_detector.hpp"

#include <algorithm>
#include <cmath>

namespace sf::perception {

std::vector<Detection> UDepthDetector::detect(const sensor::RgbdFrame& frame) {
  const auto& K = frame.intrinsics;
  const UDepthParams& P = params_;
  const int cols = (K.width + P.column_group_px - 1) / P.column_group_px;
  const double inv_min = 1.0 / frame.max_range_m, inv_max = 1.0 / frame.min_range_m;
  const int bins = static_cast<int>((inv_max - inv_min) / P.inv_depth_bin_per_m) + 1;
  umap_.assign(static_cast<std::size_t>(cols) * bins, 0.0f);
  auto binOf = [&](double z) {
    return std::clamp(static_cast<int>((1.0 / z - inv_min) / P.inv_depth_bin_per_m), 0, bins - 1);
  };
  auto binDepth = [&](int b) { return 1.0 / (inv_min + (b + 0.5) * P.inv_depth_bin_per_m); };

  // Height of each point above the floor: z_world = t_z + R.row(2) . p_camera.
  const Eigen::Vector3d r2 = frame.T_world_camera.linear().row(2).transpose();
  const double tz = frame.T_world_camera.translation().z();
  for (int v = 0; v < K.height; v += P.row_stride_px) {
    const double yv = (v - K.cy) / K.fy;
    for (int u = 0; u < K.width; ++u) {
      const std::uint16_t mm = frame.depth_mm.at(u, v);
      if (mm == 0) continue;
      const double z = mm * 1e-3;
      const double h = tz + z * (r2.x() * (u - K.cx) / K.fx + r2.y() * yv + r2.z());
      if (h < P.floor_margin_m || h > P.top_m) continue;
      umap_[static_cast<std::size_t>(binOf(z)) * cols + u / P.column_group_px] += 1.0f;
    }
  }

  // A cell is an obstacle when its points span min_column_height_m at that depth.
  // A surface whose depth lies near a bin edge spreads its noisy points over two
  // bins: a cell counts its fuller neighbour in depth as well.
  std::vector<char> on(umap_.size(), 0);
  for (int b = 0; b < bins; ++b) {
    const double rows_needed =
        P.min_column_height_m * K.fy / binDepth(b) / P.row_stride_px * P.column_group_px;
    for (int c = 0; c < cols; ++c) {
      const std::size_t i = static_cast<std::size_t>(b) * cols + c;
      if (umap_[i] <= 0.0f) continue;
      const float below = b > 0 ? umap_[i - static_cast<std::size_t>(cols)] : 0.0f;
      const float above = b + 1 < bins ? umap_[i + static_cast<std::size_t>(cols)] : 0.0f;
      on[i] = umap_[i] + std::max(below, above) >= rows_needed;
    }
  }

  // 8-connected components by flood fill.
  labels_.assign(umap_.size(), -1);
  struct Component {
    int c0, c1, b0, b1;
  };
  std::vector<Component> comps;
  std::vector<int> stack;
  for (int b = 0; b < bins; ++b)
    for (int c = 0; c < cols; ++c) {
      const std::size_t i0 = static_cast<std::size_t>(b) * cols + c;
      if (!on[i0] || labels_[i0] >= 0) continue;
      const int label = static_cast<int>(comps.size());
      comps.push_back({c, c, b, b});
      stack.assign(1, static_cast<int>(i0));
      labels_[i0] = label;
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        const int bb = i / cols, cc = i % cols;
        Component& k = comps[static_cast<std::size_t>(label)];
        k.c0 = std::min(k.c0, cc);
        k.c1 = std::max(k.c1, cc);
        k.b0 = std::min(k.b0, bb);
        k.b1 = std::max(k.b1, bb);
        for (int db = -1; db <= 1; ++db)
          for (int dc = -1; dc <= 1; ++dc) {
            const int nb = bb + db, nc = cc + dc;
            if (nb < 0 || nb >= bins || nc < 0 || nc >= cols) continue;
            const std::size_t j = static_cast<std::size_t>(nb) * cols + nc;
            if (on[j] && labels_[j] < 0) {
              labels_[j] = label;
              stack.push_back(static_cast<int>(j));
            }
          }
      }
    }

  std::vector<Detection> out;
  for (const Component& k : comps) {
    const double z_near = binDepth(k.b1), z_far = binDepth(k.b0);  // higher bin = nearer
    const int u0 = k.c0 * P.column_group_px;
    const int u1 = std::min(K.width - 1, (k.c1 + 1) * P.column_group_px - 1);
    const double width = (u1 - u0 + 1) * z_near / K.fx;
    if (width < P.min_width_m || width > P.max_width_m || z_far - z_near > P.max_depth_extent_m)
      continue;
    // Rows of the component: pixels in its columns whose depth falls in its bins.
    int v0 = K.height, v1 = -1;
    double h_lo = 1e9, h_hi = -1e9;
    for (int v = 0; v < K.height; v += P.row_stride_px) {
      const double yv = (v - K.cy) / K.fy;
      for (int u = u0; u <= u1; ++u) {
        const std::uint16_t mm = frame.depth_mm.at(u, v);
        if (mm == 0) continue;
        const double z = mm * 1e-3;
        const int b = binOf(z);
        if (b < k.b0 || b > k.b1) continue;
        const double h = tz + z * (r2.x() * (u - K.cx) / K.fx + r2.y() * yv + r2.z());
        if (h < P.floor_margin_m * 0.5 || h > P.max_height_m + 0.5) continue;
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
        h_lo = std::min(h_lo, h);
        h_hi = std::max(h_hi, h);
      }
    }
    if (v1 < v0) continue;
    const double height = h_hi;  // standing on the floor
    if (height < P.min_height_m || height > P.max_height_m || h_lo > 0.6) continue;
    Detection d;
    d.box = {static_cast<float>(u0), static_cast<float>(v0), static_cast<float>(u1),
             static_cast<float>(v1)};
    d.class_id = kClassUnknown;
    d.score = 0.5f;
    d.frame_sequence = frame.sequence;
    out.push_back(d);
  }
  return out;
}

}  // namespace sf::perception
