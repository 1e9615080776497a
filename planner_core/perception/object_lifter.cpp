#include "planner_core/perception/object_lifter.hpp"

#include <algorithm>
#include <cmath>

namespace sf::perception {

std::optional<Object3D> liftDetection(const Detection& det, const sensor::RgbdFrame& frame,
                                      const LiftParams& params) {
  const auto& K = frame.intrinsics;
  const auto& depth = frame.depth_mm;
  const int u0 = std::max(0, static_cast<int>(std::floor(det.box.u0)));
  const int u1 = std::min(K.width - 1, static_cast<int>(std::ceil(det.box.u1)));
  const int v0 = std::max(0, static_cast<int>(std::floor(det.box.v0)));
  const int v1 = std::min(K.height - 1, static_cast<int>(std::ceil(det.box.v1)));
  if (u0 > u1 || v0 > v1) return std::nullopt;

  const Eigen::Matrix3d& R = frame.T_world_camera.linear();
  const Eigen::Vector3d t = frame.T_world_camera.translation();
  const double inv_fx = 1.0 / K.fx, inv_fy = 1.0 / K.fy;

  // Samples above the floor, in camera coordinates.
  struct Sample {
    Eigen::Vector3d p_world;
    double z;
  };
  std::vector<Sample> samples;
  samples.reserve(static_cast<std::size_t>((u1 - u0) / params.pixel_stride + 1) *
                  ((v1 - v0) / params.pixel_stride + 1));
  const int bins = static_cast<int>(std::ceil(frame.max_range_m / params.bin_m)) + 1;
  std::vector<int> hist(static_cast<std::size_t>(bins), 0);
  // Pixel (u, v) at depth z in the world.
  auto toWorld = [&](int u, int v, double z) {
    return Eigen::Vector3d(
        R * Eigen::Vector3d((u - K.cx) * inv_fx * z, (v - K.cy) * inv_fy * z, z) + t);
  };
  for (int v = v0; v <= v1; v += params.pixel_stride) {
    for (int u = u0; u <= u1; u += params.pixel_stride) {
      const std::uint16_t mm = depth.at(u, v);
      if (mm == 0) continue;
      const double z = mm * 1e-3;
      const Eigen::Vector3d pw = toWorld(u, v, z);
      if (pw.z() < params.floor_margin_m) continue;
      samples.push_back({pw, z});
      ++hist[static_cast<std::size_t>(std::min(bins - 1, static_cast<int>(z / params.bin_m)))];
    }
  }
  if (static_cast<int>(samples.size()) < params.min_points) return std::nullopt;

  // Depth clusters: runs of non-empty bins separated by >= cluster_gap_bins empty ones.
  struct Cluster {
    int first, last, count;
  };
  std::vector<Cluster> clusters;
  int gap = params.cluster_gap_bins;
  for (int b = 0; b < bins; ++b) {
    if (hist[static_cast<std::size_t>(b)] == 0) {
      ++gap;
      continue;
    }
    if (gap >= params.cluster_gap_bins || clusters.empty()) clusters.push_back({b, b, 0});
    clusters.back().last = b;
    clusters.back().count += hist[static_cast<std::size_t>(b)];
    gap = 0;
  }
  int largest = 0;
  for (const auto& c : clusters) largest = std::max(largest, c.count);
  const Cluster* chosen = nullptr;
  for (const auto& c : clusters) {  // nearest first
    if (c.count >= params.dominant_fraction * largest) {
      chosen = &c;
      break;
    }
  }
  if (!chosen || chosen->count < params.min_points) return std::nullopt;
  const double z_lo = chosen->first * params.bin_m, z_hi = (chosen->last + 1) * params.bin_m;

  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double zmin = 1e9, zmax = -1e9;
  std::vector<const Sample*> kept;
  kept.reserve(static_cast<std::size_t>(chosen->count));
  for (const auto& s : samples) {
    if (s.z < z_lo || s.z >= z_hi) continue;
    kept.push_back(&s);
    sum += s.p_world.head<2>();
    zmin = std::min(zmin, s.p_world.z());
    zmax = std::max(zmax, s.p_world.z());
  }

  // The box bounds its object: what the cluster is must end near the box's top
  // and bottom. A cluster that goes on through both, in half its columns, is
  // a pillar or a wall caught at the box's edge (the person beside it too far
  // to have a depth of their own, or hidden behind it): lifted all the same
  // (something is there) and marked. Below a person's feet is the floor, and
  // the floor is not counted.
  auto inCluster = [&](int u, int v, double tolerance_m) {
    if (v < 0 || v >= K.height) return false;
    const std::uint16_t mm = depth.at(u, v);
    if (mm == 0) return false;
    const double z = mm * 1e-3;
    if (z < z_lo - tolerance_m || z >= z_hi + tolerance_m) return false;
    return toWorld(u, v, z).z() >= params.floor_margin_m;
  };
  // Probed well beyond the edge (a box may cut into its object by more than a
  // few pixels, never by a quarter of its height), in most of three rows there
  // (depth noise drops a pixel or moves it a bin).
  const int beyond = std::max(params.edge_probe_px,
                              static_cast<int>(std::lround(params.probe_beyond * (v1 - v0))));
  auto goesOn = [&](int u, int v_edge, int step) {
    int in = 0;
    for (int k = 0; k < 3; ++k) in += inCluster(u, v_edge + step * (beyond + k), params.bin_m);
    return in >= 2;
  };
  // Or, from a camera near the floor (a climb, a descent), where the check
  // below the box cannot tell a pillar's foot from the floor: it goes on above
  // the top while what of it the box holds ends lower than any grown person's
  // head, so the box's own object is farther. (A box cut by the image's bottom
  // holds only part of anyone.)
  const bool cut_bottom = v1 >= K.height - 1 - params.border_px;
  const bool short_of_a_person =
      !cut_bottom && t.z() < params.low_camera_m && zmax < params.min_person_height_m;
  int columns = 0, through = 0;
  for (int u = u0; u <= u1; u += params.pixel_stride) {
    bool has = false;
    for (int v = v0; v <= v1 && !has; v += params.pixel_stride) has = inCluster(u, v, 0.0);
    if (!has) continue;
    ++columns;
    through += goesOn(u, v0, -1) && (short_of_a_person || goesOn(u, v1, 1));
  }
  const bool through_structure = through >= params.through_share * columns;

  const Eigen::Vector2d surface = sum / static_cast<double>(kept.size());

  // Across and along the horizontal viewing direction.
  Eigen::Vector2d along = surface - t.head<2>();
  if (along.norm() < 1e-6) return std::nullopt;
  along.normalize();
  const Eigen::Vector2d across(-along.y(), along.x());
  std::vector<double> lateral;
  lateral.reserve(kept.size());
  for (const Sample* s : kept) lateral.push_back(across.dot(s->p_world.head<2>()));
  // Robust width: 2nd to 98th percentile of the lateral spread.
  const auto lo_it = lateral.begin() + static_cast<std::ptrdiff_t>(0.02 * (lateral.size() - 1));
  std::nth_element(lateral.begin(), lo_it, lateral.end());
  double lat_lo = *lo_it;
  const auto hi_it = lateral.begin() + static_cast<std::ptrdiff_t>(0.98 * (lateral.size() - 1));
  std::nth_element(lateral.begin(), hi_it, lateral.end());
  double lat_hi = *hi_it;
  double width = lat_hi - lat_lo;

  const double lo_dim = std::min(params.footprint_long_m, params.footprint_short_m);
  const double hi_dim = std::max(params.footprint_long_m, params.footprint_short_m);
  // A box cut by the image's left or right border holds only part of its
  // object, and the visible part's centre is not the object's: a person
  // coming into view would seem to walk sideways, as fast as the camera turns.
  // The hidden side is completed to a typical width (the mean of the
  // footprint), on the side of the border.
  const bool cut_left = u0 <= params.border_px;
  const bool cut_right = u1 >= K.width - 1 - params.border_px;
  const double typical = 0.5 * (lo_dim + hi_dim);
  bool cut = false;
  if (cut_left != cut_right && width < typical) {
    // A sliver says too little of where its object is: not lifted.
    if (width < params.min_cut_width_m) return std::nullopt;
    // The image's +u axis seen across the view: which side the border is on.
    const bool right_is_across = across.dot(R.col(0).head<2>()) >= 0.0;
    if (cut_right == right_is_across)
      lat_hi = lat_lo + typical;
    else
      lat_lo = lat_hi - typical;
    width = typical;
    cut = true;
  }

  // Seeing the long side (width ~ long) means the body extends short/2 behind the
  // surface, and the other way round; in between, interpolate.
  const double behind = std::clamp(0.5 * (lo_dim + hi_dim - width), 0.5 * lo_dim, 0.5 * hi_dim);

  Object3D o;
  const Eigen::Vector2d c = surface + along * behind;
  const double lat_mid = 0.5 * (lat_lo + lat_hi);
  const Eigen::Vector2d c_lat = c + across * (lat_mid - across.dot(c));  // centre across, too
  if (zmin < 0.3) zmin = 0.0;                                            // standing on the floor
  o.centroid_world = Eigen::Vector3d(c_lat.x(), c_lat.y(), 0.5 * (zmin + zmax));
  const double half_w = 0.5 * std::max(width, lo_dim);
  Eigen::Vector3d lo(1e9, 1e9, zmin), hi(-1e9, -1e9, zmax);
  for (double a : {-behind, behind})
    for (double b : {-half_w, half_w}) {
      const Eigen::Vector2d corner = c_lat + along * a + across * b;
      lo.head<2>() = lo.head<2>().cwiseMin(corner);
      hi.head<2>() = hi.head<2>().cwiseMax(corner);
    }
  o.box_world = {lo, hi};
  o.visible_width_m = width;
  o.class_id = det.class_id;
  o.score = det.score;
  o.points = static_cast<int>(kept.size());
  o.frame_sequence = frame.sequence;
  o.stamp_s = frame.stamp_s;
  o.box2d = det.box;
  o.through_structure = through_structure;
  o.cut_by_border = cut;
  return o;
}

}  // namespace sf::perception
