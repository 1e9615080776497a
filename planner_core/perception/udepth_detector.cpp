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

  // The front surface, per U-map column: the nearest tall cell, refined to the
  // mean depth of the column's points in that cell and its neighbours. A
  // person is a run of columns whose front depth changes smoothly, cut from
  // what lies beside it by a jump in depth (a person 0.5 m from a wall stands
  // in front of the wall beside it: paper Fig. 5 d-e merges them in the
  // U-map; the front profile does not).
  std::vector<int> front(static_cast<std::size_t>(cols), -1);
  for (int c = 0; c < cols; ++c)
    for (int b = bins - 1; b >= 0; --b)
      if (on[static_cast<std::size_t>(b) * cols + c]) {
        front[static_cast<std::size_t>(c)] = b;
        break;
      }
  std::vector<double> z_sum(static_cast<std::size_t>(cols), 0.0);
  std::vector<int> z_n(static_cast<std::size_t>(cols), 0);
  for (int v = 0; v < K.height; v += P.row_stride_px) {
    const double yv = (v - K.cy) / K.fy;
    for (int u = 0; u < K.width; ++u) {
      const int c = u / P.column_group_px;
      const int f = front[static_cast<std::size_t>(c)];
      if (f < 0) continue;
      const std::uint16_t mm = frame.depth_mm.at(u, v);
      if (mm == 0) continue;
      const double z = mm * 1e-3;
      if (std::abs(binOf(z) - f) > 1) continue;
      const double h = tz + z * (r2.x() * (u - K.cx) / K.fx + r2.y() * yv + r2.z());
      if (h < P.floor_margin_m || h > P.top_m) continue;
      z_sum[static_cast<std::size_t>(c)] += z;
      ++z_n[static_cast<std::size_t>(c)];
    }
  }
  std::vector<double> z_front(static_cast<std::size_t>(cols), 0.0);
  for (int c = 0; c < cols; ++c)
    if (z_n[static_cast<std::size_t>(c)] > 0)
      z_front[static_cast<std::size_t>(c)] =
          z_sum[static_cast<std::size_t>(c)] / z_n[static_cast<std::size_t>(c)];
  auto jump = [&](double za, double zb) {
    return std::abs(za - zb) > std::max(P.min_jump_m, P.jump_per_m * std::min(za, zb));
  };

  auto pointAt = [&](int c) {  // the column's front point, top-down (lateral, depth)
    const double z = z_front[static_cast<std::size_t>(c)];
    const double uc = (c + 0.5) * P.column_group_px;
    return Eigen::Vector2d((uc - K.cx) / K.fx * z, z);
  };
  struct Segment {
    int c0, c1;
  };
  std::vector<Segment> runs;
  for (int c = 0; c < cols;) {
    if (z_front[static_cast<std::size_t>(c)] <= 0) {
      ++c;
      continue;
    }
    Segment s{c, c};
    int last = c;
    for (int n = c + 1; n < cols && n - last <= 2; ++n) {  // a one-column hole is bridged
      if (z_front[static_cast<std::size_t>(n)] <= 0) continue;
      if (jump(z_front[static_cast<std::size_t>(n)], z_front[static_cast<std::size_t>(last)]))
        break;
      last = s.c1 = n;
    }
    runs.push_back(s);
    c = last + 1;
  }
  // Without a step in depth, a person seen at a slant joins the wall behind
  // their side: each run is split into straight pieces (Douglas-Peucker on
  // the front points), and a long straight piece (a wall) is an object of its
  // own; the short pieces between long ones form one object (a body's front
  // and side faces).
  std::vector<Segment> segments;
  std::vector<int> valid, breaks;
  for (const Segment& r : runs) {
    valid.clear();
    for (int c = r.c0; c <= r.c1; ++c)
      if (z_front[static_cast<std::size_t>(c)] > 0) valid.push_back(c);
    breaks.assign(1, 0);
    std::vector<std::pair<int, int>> todo = {{0, static_cast<int>(valid.size()) - 1}};
    while (!todo.empty()) {
      const auto [a, b] = todo.back();
      todo.pop_back();
      if (b - a < 2) continue;
      const Eigen::Vector2d pa = pointAt(valid[static_cast<std::size_t>(a)]);
      const Eigen::Vector2d d = pointAt(valid[static_cast<std::size_t>(b)]) - pa;
      const double len = std::max(1e-9, d.norm());
      int worst = -1;
      double worst_dev = 0;
      for (int i = a + 1; i < b; ++i) {
        const Eigen::Vector2d q = pointAt(valid[static_cast<std::size_t>(i)]) - pa;
        const double dev = std::abs(d.x() * q.y() - d.y() * q.x()) / len;
        const double tol = std::max(P.min_line_tol_m, P.line_tol_per_m * pa.y());
        if (dev > tol && dev > worst_dev) {
          worst_dev = dev;
          worst = i;
        }
      }
      if (worst < 0) continue;
      breaks.push_back(worst);
      todo.push_back({a, worst});
      todo.push_back({worst, b});
    }
    breaks.push_back(static_cast<int>(valid.size()) - 1);
    std::sort(breaks.begin(), breaks.end());
    breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
    int open = -1;  // first column of the short pieces being gathered
    for (std::size_t i = 0; i + 1 < breaks.size(); ++i) {
      const int ca = valid[static_cast<std::size_t>(breaks[i])];
      const int cb = valid[static_cast<std::size_t>(breaks[i + 1])];
      if ((pointAt(cb) - pointAt(ca)).norm() >= P.wall_piece_m) {
        if (open >= 0 && ca - 1 >= open) segments.push_back({open, ca - 1});
        segments.push_back({ca, cb});
        open = -1;
      } else if (open < 0) {
        open = i == 0 ? ca : ca + 1;
      }
    }
    if (open >= 0) segments.push_back({open, r.c1});
    if (breaks.size() < 2) segments.push_back(r);  // a single column
  }
  detail_.clear();

  std::vector<Detection> out;
  for (const Segment& k : segments) {
    const int u0 = k.c0 * P.column_group_px;
    const int u1 = std::min(K.width - 1, (k.c1 + 1) * P.column_group_px - 1);
    double z_lo = 1e9, z_hi = 0;
    for (int c = k.c0; c <= k.c1; ++c) {
      const double z = z_front[static_cast<std::size_t>(c)];
      if (z <= 0) continue;
      z_lo = std::min(z_lo, z);
      z_hi = std::max(z_hi, z);
    }
    // Width: the chord between the first and the last column's front points.
    int first = k.c0, last = k.c1;
    while (first < last && z_front[static_cast<std::size_t>(first)] <= 0) ++first;
    while (last > first && z_front[static_cast<std::size_t>(last)] <= 0) --last;
    const double width = (pointAt(last) - pointAt(first)).norm() +
                         static_cast<double>(P.column_group_px) * z_lo / K.fx;
    UDepthCandidate cand{u0, u1, z_lo, z_hi, width, 0, 0, false};
    if (width < P.min_width_m || width > P.max_width_m || z_hi - z_lo > P.max_depth_extent_m) {
      detail_.push_back(cand);
      continue;
    }
    // Rows of the object: pixels in its columns at their column's front depth
    // (within the depth noise: what is behind, a wall above the head, is not
    // it). Its top is the median of its columns' tops: at a body's edge the
    // wall behind can pass for its surface.
    int v1 = -1;
    double h_lo = 1e9;
    const int ncols = k.c1 - k.c0 + 1;
    col_top_h_.assign(static_cast<std::size_t>(ncols), -1e9);
    col_top_v_.assign(static_cast<std::size_t>(ncols), K.height);
    for (int v = 0; v < K.height; v += P.row_stride_px) {
      const double yv = (v - K.cy) / K.fy;
      for (int u = u0; u <= u1; ++u) {
        const std::uint16_t mm = frame.depth_mm.at(u, v);
        if (mm == 0) continue;
        const double z = mm * 1e-3;
        const int c = u / P.column_group_px;
        const double zf = z_front[static_cast<std::size_t>(c)];
        if (zf <= 0 ||
            std::abs(z - zf) >
                std::max(P.min_surface_tol_m, P.surface_sigmas * P.depth_sigma_per_m2 * zf * zf))
          continue;
        const double h = tz + z * (r2.x() * (u - K.cx) / K.fx + r2.y() * yv + r2.z());
        if (h < P.floor_margin_m * 0.5) continue;
        const auto i = static_cast<std::size_t>(c - k.c0);
        col_top_h_[i] = std::max(col_top_h_[i], h);
        col_top_v_[i] = std::min(col_top_v_[i], v);
        v1 = std::max(v1, v);
        h_lo = std::min(h_lo, h);
      }
    }
    if (v1 < 0) continue;
    std::erase(col_top_h_, -1e9);
    std::erase(col_top_v_, K.height);
    const auto mid = col_top_h_.size() / 2;
    std::nth_element(col_top_h_.begin(), col_top_h_.begin() + static_cast<long>(mid),
                     col_top_h_.end());
    std::nth_element(col_top_v_.begin(), col_top_v_.begin() + static_cast<long>(mid),
                     col_top_v_.end());
    const double h_hi = col_top_h_[mid];
    const int v0 = col_top_v_[mid];
    cand.height_m = h_hi;
    cand.bottom_m = h_lo;
    // A person's shape: standing on the floor (unless the image cuts the
    // feet off) and no taller than a person: a pillar or a wall's end is seen
    // above that, or runs out of the top of the image higher than the
    // tallest person's head.
    const bool feet_cut = v1 + P.row_stride_px >= K.height;
    const bool head_cut = v0 < P.row_stride_px;  // it runs out of the image at the top
    cand.person_shaped = h_hi >= P.min_height_m && h_hi <= P.max_height_m &&
                         !(head_cut && h_hi >= P.tallest_top_m) &&
                         (feet_cut || h_lo <= P.max_bottom_m);
    detail_.push_back(cand);
    if (!cand.person_shaped) continue;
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
