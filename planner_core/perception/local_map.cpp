#include "planner_core/perception/local_map.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace sf::perception {

namespace {

int floorDiv(double x) {
  return static_cast<int>(std::floor(x));
}

// One-dimensional squared Euclidean distance transform (Felzenszwalb &
// Huttenlocher 2012): f[q] <- min_p (q - p)^2 + f[p], over n samples with a
// stride, through the lower envelope of parabolas. All f must be finite: the
// caller uses the saturation value for "no obstacle", which is exact for every
// result below it.
void edt1d(float* f, int n, std::size_t stride, std::vector<float>& d, std::vector<int>& v,
           std::vector<float>& z) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  int k = 0;
  v[0] = 0;
  z[0] = -kInf;
  z[1] = kInf;
  for (int q = 1; q < n; ++q) {
    const float fq = f[q * stride] + static_cast<float>(q) * q;
    float s;
    while (true) {  // z[0] = -inf ends the loop at k = 0
      const int p = v[k];
      s = (fq - (f[p * stride] + static_cast<float>(p) * p)) / (2.0f * static_cast<float>(q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < static_cast<float>(q)) ++k;
    const float dq = static_cast<float>(q - v[k]);
    d[q] = dq * dq + f[v[k] * stride];
  }
  for (int q = 0; q < n; ++q) f[q * stride] = d[q];
}

}  // namespace

LocalMap::LocalMap(const LocalMapParams& params) : params_(params) {
  for (int a = 0; a < 3; ++a) {
    const int n = params.size_voxels[a];
    if (n < 8 || (n & (n - 1)) != 0)
      throw std::invalid_argument("LocalMapParams::size_voxels must be powers of two >= 8, got " +
                                  std::to_string(n));
  }
  auto q = [](float v) { return static_cast<int>(std::lround(v / kLogOddsUnit)); };
  hit_q_ = q(params.hit_logodds);
  miss_q_ = q(params.miss_logodds);
  min_q_ = std::max(-128, q(params.min_logodds));
  max_q_ = std::min(127, q(params.max_logodds));
  occupied_q_ = q(params.occupied_logodds);
  blocks_y_ = params.size_voxels.y() / 8;
  blocks_z_ = params.size_voxels.z() / 8;
  const std::size_t n = static_cast<std::size_t>(params.size_voxels.prod());
  logodds_.assign(n, 0);
  stamp_.assign(n, 0);
  age_.assign(n, 0);
  seen_.assign(n, kNeverSeen);
  origin_ = Eigen::Vector3i(-params.size_voxels.x() / 2, -params.size_voxels.y() / 2,
                            floorDiv(params.window_z_min_m / params.resolution_m));
}

Eigen::Vector3i LocalMap::toIndex(const Eigen::Vector3d& p) const {
  const double r = params_.resolution_m;
  return {floorDiv(p.x() / r), floorDiv(p.y() / r), floorDiv(p.z() / r)};
}

bool LocalMap::inWindow(const Eigen::Vector3i& g) const {
  const Eigen::Vector3i l = g - origin_;
  return (l.array() >= 0).all() && (l.array() < params_.size_voxels.array()).all();
}

bool LocalMap::inWindow(const Eigen::Vector3d& p) const {
  return inWindow(toIndex(p));
}

std::size_t LocalMap::ringIndex(int rx, int ry, int rz) const {
  const std::size_t block =
      (static_cast<std::size_t>(rx >> 3) * blocks_y_ + static_cast<std::size_t>(ry >> 3)) *
          blocks_z_ +
      static_cast<std::size_t>(rz >> 3);
  return block << 9 | static_cast<std::size_t>((rx & 7) << 6 | (ry & 7) << 3 | (rz & 7));
}

std::size_t LocalMap::storage(const Eigen::Vector3i& g) const {
  // Sizes are powers of two: the ring coordinate is the low bits (two's
  // complement makes this a positive modulo for negative indices too).
  const Eigen::Vector3i& S = params_.size_voxels;
  return ringIndex(g.x() & (S.x() - 1), g.y() & (S.y() - 1), g.z() & (S.z() - 1));
}

Eigen::Vector3d LocalMap::center(const Eigen::Vector3i& g) const {
  return (g.cast<double>() + Eigen::Vector3d::Constant(0.5)) * params_.resolution_m;
}

void LocalMap::clearSlab(int axis, int from, int to) {
  const Eigen::Vector3i& S = params_.size_voxels;
  if (to - from >= S[axis]) {
    std::fill(logodds_.begin(), logodds_.end(), 0);
    std::fill(age_.begin(), age_.end(), 0);
    std::fill(seen_.begin(), seen_.end(), kNeverSeen);
    return;
  }
  for (int g = from; g < to; ++g) {
    int r[3];
    r[axis] = g & (S[axis] - 1);
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    for (r[a1] = 0; r[a1] < S[a1]; ++r[a1])
      for (r[a2] = 0; r[a2] < S[a2]; ++r[a2]) {
        const std::size_t i = ringIndex(r[0], r[1], r[2]);
        logodds_[i] = 0;
        age_[i] = 0;
        seen_[i] = kNeverSeen;
      }
  }
}

void LocalMap::recenter(const Eigen::Vector3d& p) {
  const Eigen::Vector3i& S = params_.size_voxels;
  const Eigen::Vector3d mid = 0.5 * (windowMin() + windowMax());
  if (centered_ && (p - mid).head<2>().norm() < params_.recenter_distance_m) return;
  centered_ = true;
  ++version_;
  Eigen::Vector3i next = origin_;
  const Eigen::Vector3i g = toIndex(p);
  next.x() = g.x() - S.x() / 2;
  next.y() = g.y() - S.y() / 2;
  for (int axis = 0; axis < 2; ++axis) {
    const int o = origin_[axis], n = next[axis];
    if (n > o) clearSlab(axis, o, std::min(n, o + S[axis]));
    if (n < o) clearSlab(axis, std::max(n + S[axis], o), o + S[axis]);
  }
  origin_ = next;
}

void LocalMap::integrate(const sensor::RgbdFrame& frame, std::span<const geometry::Aabb> exclude) {
  // Stamps (one byte per voxel, to keep the array small in cache): 2k + 1 = end
  // voxel of a ray in frame k, 2k + 2 = already updated in frame k; k cycles 0..126.
  ++frames_;
  ++version_;
  const auto seen_mark = static_cast<std::uint16_t>(frames_ & 0x7fff);
  if (++frame_stamp_ >= 127) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    frame_stamp_ = 0;
  }
  const auto end_mark = static_cast<std::uint8_t>(2 * frame_stamp_ + 1);
  const auto done_mark = static_cast<std::uint8_t>(2 * frame_stamp_ + 2);
  const auto& K = frame.intrinsics;
  const Eigen::Matrix3d& R = frame.T_world_camera.linear();
  const Eigen::Vector3d origin_w = frame.T_world_camera.translation();

  struct RayEnd {
    Eigen::Vector3d p;
    Eigen::Vector3i g;
    bool hit;
    bool ends;    ///< the first ray of this frame to end in its voxel: the voxel's evidence
    bool carves;  ///< walked back to the camera for free space
  };
  std::vector<RayEnd> ends;
  ends.reserve(4096);
  last_hits_.clear();
  const int stride = std::max(1, params_.pixel_stride);
  const int carve = stride * std::max(1, params_.free_space_stride);
  for (int v = stride / 2; v < K.height; v += stride) {
    for (int u = stride / 2; u < K.width; u += stride) {
      const std::uint16_t mm = frame.depth_mm.at(u, v);
      if (mm == 0) continue;  // no return: no information
      const bool carves = (u - stride / 2) % carve == 0 && (v - stride / 2) % carve == 0;
      const double z = mm * 1e-3;
      const Eigen::Vector3d p =
          R * Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z) + origin_w;
      const Eigen::Vector3i g = toIndex(p);
      bool hit = true;
      for (const auto& box : exclude)
        if (box.contains(p)) hit = false;
      bool first = true;
      if (inWindow(g)) {
        const std::size_t s = storage(g);
        first = stamp_[s] != end_mark;  // else this voxel already ends a ray
        stamp_[s] = end_mark;
      }
      if (first || carves) ends.push_back({p, g, hit, first, carves});
    }
  }

  // Free space: every voxel a carving ray passes before its end voxel (Amanatides
  // & Woo), walked from the end toward the camera, each voxel updated once per
  // frame however many rays pass it. Every ray is walked the whole way: a walk
  // that stopped where an earlier ray had been left out whatever that ray had
  // itself skipped, and rays processed after their neighbours (the lower half of
  // the view) freed only their last voxel or two.
  const float r = static_cast<float>(params_.resolution_m);
  const Eigen::Vector3i& S = params_.size_voxels;
  const Eigen::Vector3i g0 = toIndex(origin_w);
  const Eigen::Vector3f o = origin_w.cast<float>();
  const int masks[3] = {S.x() - 1, S.y() - 1, S.z() - 1};
  for (const RayEnd& e : ends) {
    if (!e.carves) continue;
    const Eigen::Vector3f start = e.p.cast<float>();
    const Eigen::Vector3f d = o - start;
    int step[3];
    float t_max[3], t_delta[3];
    for (int a = 0; a < 3; ++a) {
      step[a] = d[a] > 0 ? 1 : (d[a] < 0 ? -1 : 0);
      const float boundary = static_cast<float>(e.g[a] + (step[a] > 0 ? 1 : 0)) * r;
      t_max[a] =
          step[a] != 0 ? (boundary - start[a]) / d[a] : std::numeric_limits<float>::infinity();
      t_delta[a] = step[a] != 0 ? r / std::abs(d[a]) : std::numeric_limits<float>::infinity();
    }
    int l[3] = {e.g.x() - origin_.x(), e.g.y() - origin_.y(),
                e.g.z() - origin_.z()};  // window-local
    int ring[3] = {e.g.x() & masks[0], e.g.y() & masks[1], e.g.z() & masks[2]};
    for (int remaining = (e.g - g0).cwiseAbs().sum(); remaining > 0; --remaining) {
      const int a =
          t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
      l[a] += step[a];
      ring[a] = (ring[a] + step[a]) & masks[a];
      t_max[a] += t_delta[a];
      if (static_cast<unsigned>(l[0]) >= static_cast<unsigned>(S.x()) ||
          static_cast<unsigned>(l[1]) >= static_cast<unsigned>(S.y()) ||
          static_cast<unsigned>(l[2]) >= static_cast<unsigned>(S.z()))
        continue;
      const std::size_t s_idx = ringIndex(ring[0], ring[1], ring[2]);
      std::uint8_t& st = stamp_[s_idx];
      if (st == done_mark || st == end_mark) continue;  // freed already, or a ray's end
      st = done_mark;
      seen_[s_idx] = seen_mark;
      addLogOdds(s_idx, miss_q_);
      if (logodds_[s_idx] <= occupied_q_) age_[s_idx] = 0;
    }
  }
  // Obstacles: the end voxels, unless they belong to a moving object.
  for (const RayEnd& e : ends) {
    if (!e.ends || !inWindow(e.g)) continue;
    const std::size_t s = storage(e.g);
    if (e.hit) {
      addLogOdds(s, hit_q_);
      last_hits_.push_back(center(e.g));
    } else {
      addLogOdds(s, miss_q_);
    }
    seen_[s] = seen_mark;
    if (logodds_[s] > occupied_q_) {
      if (e.hit && age_[s] < 255) ++age_[s];
    } else {
      age_[s] = 0;
    }
    stamp_[s] = done_mark;
  }
}

void LocalMap::clear(std::span<const geometry::Aabb> boxes, int keep_seen_frames) {
  ++version_;
  for (const auto& b : boxes) {
    const Eigen::Vector3i lo = toIndex(b.min).cwiseMax(origin_);
    const Eigen::Vector3i hi =
        toIndex(b.max).cwiseMin(origin_ + params_.size_voxels - Eigen::Vector3i::Ones());
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z) {
          const std::size_t i = storage({x, y, z});
          if (keep_seen_frames > 0 && age_[i] >= keep_seen_frames) continue;
          logodds_[i] = static_cast<std::int8_t>(min_q_);
          age_[i] = 0;
        }
  }
}

int LocalMap::framesSinceSeen(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  if (!inWindow(g)) return std::numeric_limits<int>::max();
  const std::uint16_t s = seen_[storage(g)];
  if (s == kNeverSeen) return std::numeric_limits<int>::max();
  return framesSince(s);
}

int LocalMap::framesSince(std::uint16_t mark) const {
  // Marks are frame numbers modulo 2^15: an age beyond that (18 min at 30 Hz)
  // reads as its remainder.
  return static_cast<int>((static_cast<std::uint32_t>(frames_) - mark) & 0x7fff);
}

int LocalMap::occupiedFrames(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  return inWindow(g) ? age_[storage(g)] : 0;
}

bool LocalMap::isOccupied(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  return inWindow(g) && logodds_[storage(g)] > occupied_q_;
}

float LocalMap::logOdds(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  return inWindow(g) ? logodds_[storage(g)] * kLogOddsUnit : 0.0f;
}

std::vector<Eigen::Vector3d> LocalMap::occupiedVoxels() const {
  std::vector<Eigen::Vector3d> out;
  const Eigen::Vector3i& S = params_.size_voxels;
  for (int x = 0; x < S.x(); ++x)
    for (int y = 0; y < S.y(); ++y)
      for (int z = 0; z < S.z(); ++z) {
        const Eigen::Vector3i g = origin_ + Eigen::Vector3i(x, y, z);
        if (logodds_[storage(g)] > occupied_q_) out.push_back(center(g));
      }
  return out;
}

void LocalMap::updateDistanceField() {
  updateDistanceField(geometry::Aabb{windowMin(), windowMax()});
}

void LocalMap::updateDistanceField(const geometry::Aabb& region) {
  const Eigen::Vector3i w_lo = origin_,
                        w_hi = origin_ + params_.size_voxels - Eigen::Vector3i::Ones();
  const int margin = static_cast<int>(std::ceil(params_.distance_max_m / params_.resolution_m));
  valid_lo_ = toIndex(region.min).cwiseMax(w_lo);
  valid_hi_ = toIndex(region.max).cwiseMin(w_hi);
  if (field_version_ == version_ && (valid_lo_.array() >= field_lo_.array()).all() &&
      (valid_hi_.array() <= field_hi_.array()).all())
    return;  // the field computed for a larger region, of the same map, holds the same values
  field_version_ = version_;
  field_lo_ = valid_lo_;
  field_hi_ = valid_hi_;
  // Computed over the region grown by the saturation distance, so that obstacles
  // just outside it count.
  distance_lo_ = (valid_lo_ - Eigen::Vector3i::Constant(margin)).cwiseMax(w_lo);
  const Eigen::Vector3i hi = (valid_hi_ + Eigen::Vector3i::Constant(margin)).cwiseMin(w_hi);
  distance_dims_ = (hi - distance_lo_ + Eigen::Vector3i::Ones()).cwiseMax(Eigen::Vector3i::Zero());
  const Eigen::Vector3i& D = distance_dims_;
  distance_.assign(static_cast<std::size_t>(D.prod()), 0.0f);
  if (D.prod() == 0) return;

  const float cap = static_cast<float>(params_.distance_max_m / params_.resolution_m);
  const float cap2 = cap * cap;
  // Layout ((x * Dy) + y) * Dz + z. "No obstacle" is the saturation value, which
  // is exact for every distance below it (see edt1d).
  const Eigen::Vector3i& S = params_.size_voxels;
  const int floor_z = toIndex(Eigen::Vector3d(0, 0, params_.distance_floor_m)).z();
  for (int x = 0; x < D.x(); ++x)
    for (int y = 0; y < D.y(); ++y) {
      float* row = distance_.data() + (static_cast<std::size_t>(x) * D.y() + y) * D.z();
      const int rx = (distance_lo_.x() + x) & (S.x() - 1),
                ry = (distance_lo_.y() + y) & (S.y() - 1);
      for (int z = 0; z < D.z(); ++z) {
        const int gz = distance_lo_.z() + z;
        row[z] = gz >= floor_z && logodds_[ringIndex(rx, ry, gz & (S.z() - 1))] > occupied_q_
                     ? 0.0f
                     : cap2;
      }
    }
  const int n_max = D.maxCoeff();
  std::vector<float> line(static_cast<std::size_t>(n_max)), d(static_cast<std::size_t>(n_max)),
      zb(static_cast<std::size_t>(n_max) + 1);
  std::vector<int> v(static_cast<std::size_t>(n_max));
  const std::size_t dz = static_cast<std::size_t>(D.z()),
                    dyz = static_cast<std::size_t>(D.y()) * dz;
  // Each pass copies its line into a contiguous buffer (strided lines are slow).
  // Only the span from reach before the line's first value below saturation to
  // reach after its last is transformed: beyond, every value is more than the
  // saturation distance from any of them and stays saturated (a line holding
  // only the saturation value, most lines of a sparse map, is skipped whole).
  // Within the span the result is the same as over the whole line: what is
  // left out adds only parabolas at or above saturation.
  const int reach = static_cast<int>(std::ceil(cap));
  auto pass = [&](float* first, int n, std::size_t stride) {
    int lo = n, hi = -1;
    for (int q = 0; q < n; ++q) {
      line[static_cast<std::size_t>(q)] = first[q * stride];
      if (line[static_cast<std::size_t>(q)] < cap2) {
        lo = std::min(lo, q);
        hi = q;
      }
    }
    if (hi < 0) return;
    lo = std::max(0, lo - reach);
    hi = std::min(n - 1, hi + reach);
    edt1d(line.data() + lo, hi - lo + 1, 1, d, v, zb);
    for (int q = lo; q <= hi; ++q) first[q * stride] = line[static_cast<std::size_t>(q)];
  };
  for (std::size_t xy = 0; xy < static_cast<std::size_t>(D.x()) * D.y(); ++xy)
    pass(distance_.data() + xy * dz, D.z(), 1);
  for (int x = 0; x < D.x(); ++x)
    for (int z = 0; z < D.z(); ++z) pass(distance_.data() + x * dyz + z, D.y(), dz);
  for (int y = 0; y < D.y(); ++y)
    for (int z = 0; z < D.z(); ++z) pass(distance_.data() + y * dz + z, D.x(), dyz);
  const float r = static_cast<float>(params_.resolution_m);
  for (float& e : distance_) e = std::sqrt(std::min(e, cap2)) * r;
}

double LocalMap::distanceAtIndex(const Eigen::Vector3i& g) const {
  const Eigen::Vector3i l = (g - distance_lo_)
                                .cwiseMax(Eigen::Vector3i::Zero())
                                .cwiseMin(distance_dims_ - Eigen::Vector3i::Ones());
  return distance_[(static_cast<std::size_t>(l.x()) * distance_dims_.y() + l.y()) *
                       distance_dims_.z() +
                   l.z()];
}

double LocalMap::distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  const double r = params_.resolution_m;
  const Eigen::Vector3d c = p / r - Eigen::Vector3d::Constant(0.5);  // voxel centres at integers
  const Eigen::Vector3i base(floorDiv(c.x()), floorDiv(c.y()), floorDiv(c.z()));
  if ((base.array() < valid_lo_.array()).any() || (base.array() + 1 > valid_hi_.array()).any()) {
    if (gradient) gradient->setZero();
    return params_.distance_max_m;
  }
  const Eigen::Vector3d f = c - base.cast<double>();
  double v[2][2][2];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) v[i][j][k] = distanceAtIndex(base + Eigen::Vector3i(i, j, k));
  // Trilinear interpolation and its exact gradient.
  const double v00 = v[0][0][0] * (1 - f.x()) + v[1][0][0] * f.x();
  const double v01 = v[0][0][1] * (1 - f.x()) + v[1][0][1] * f.x();
  const double v10 = v[0][1][0] * (1 - f.x()) + v[1][1][0] * f.x();
  const double v11 = v[0][1][1] * (1 - f.x()) + v[1][1][1] * f.x();
  const double v0 = v00 * (1 - f.y()) + v10 * f.y();
  const double v1 = v01 * (1 - f.y()) + v11 * f.y();
  const double value = v0 * (1 - f.z()) + v1 * f.z();
  if (gradient) {
    auto lerp2 = [&](double a00, double a10, double a01, double a11) {  // over (y, z)
      return (a00 * (1 - f.y()) + a10 * f.y()) * (1 - f.z()) +
             (a01 * (1 - f.y()) + a11 * f.y()) * f.z();
    };
    const double dx = lerp2(v[1][0][0] - v[0][0][0], v[1][1][0] - v[0][1][0],
                            v[1][0][1] - v[0][0][1], v[1][1][1] - v[0][1][1]);
    const double dy = (v10 - v00) * (1 - f.z()) + (v11 - v01) * f.z();
    const double dz = v1 - v0;
    *gradient = Eigen::Vector3d(dx, dy, dz) / r;
  }
  return value;
}

void LocalMap::summarizeColumns(int slice_voxels, float min_logodds,
                                std::vector<ColumnSummary>* out, int recent_frames) const {
  out->clear();
  if (!centered_ || slice_voxels < 1) return;
  const double r = params_.resolution_m;
  const int q = static_cast<int>(std::lround(min_logodds / kLogOddsUnit));
  const Eigen::Vector3i& S = params_.size_voxels;
  // Heights are slices of world z from the floor height up.
  const double z0 = params_.distance_floor_m;
  out->reserve(static_cast<std::size_t>(S.x()) * static_cast<std::size_t>(S.y()));
  for (int x = origin_.x(); x < origin_.x() + S.x(); ++x)
    for (int y = origin_.y(); y < origin_.y() + S.y(); ++y) {
      ColumnSummary c;
      c.center_m = Eigen::Vector2d((x + 0.5) * r, (y + 0.5) * r);
      for (int z = origin_.z(); z < origin_.z() + S.z(); ++z) {
        const double zc = (z + 0.5) * r;
        if (zc < z0) continue;
        const int k = static_cast<int>((zc - z0) / (slice_voxels * r));
        if (k >= 16) break;
        const std::size_t i = storage({x, y, z});
        if (seen_[i] == kNeverSeen) continue;
        const auto bit = static_cast<std::uint16_t>(1u << k);
        c.seen |= bit;
        if (logodds_[i] >= q) c.occupied |= bit;
        if (recent_frames > 0 && framesSince(seen_[i]) < recent_frames) c.recent |= bit;
      }
      if (c.seen) out->push_back(c);
    }
}

}  // namespace sf::perception
