#include "planner_core/perception/local_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sf::perception {

namespace {

int floorDiv(double x) { return static_cast<int>(std::floor(x)); }
int positiveMod(int a, int m) {
  const int r = a % m;
  return r < 0 ? r + m : r;
}

// One-dimensional squared Euclidean distance transform (Felzenszwalb &
// Huttenlocher 2012): f[q] <- min_p (q - p)^2 + f[p], over n samples with a
// stride, through the lower envelope of parabolas. All f must be finite: the
// caller uses the saturation value for "no obstacle", which is exact for every
// result below it.
void edt1d(float* f, int n, std::size_t stride, std::vector<float>& d, std::vector<int>& v, std::vector<float>& z) {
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
  const std::size_t n = static_cast<std::size_t>(params.size_voxels.prod());
  logodds_.assign(n, 0.0f);
  distance_.assign(n, static_cast<float>(params.distance_max_m));
  stamp_.assign(n, 0);
  origin_ = Eigen::Vector3i(-params.size_voxels.x() / 2, -params.size_voxels.y() / 2,
                            floorDiv(params.window_z_min_m / params.resolution_m));
  distance_origin_ = origin_;
}

Eigen::Vector3i LocalMap::toIndex(const Eigen::Vector3d& p) const {
  const double r = params_.resolution_m;
  return {floorDiv(p.x() / r), floorDiv(p.y() / r), floorDiv(p.z() / r)};
}

bool LocalMap::inWindow(const Eigen::Vector3i& g) const {
  const Eigen::Vector3i l = g - origin_;
  return (l.array() >= 0).all() && (l.array() < params_.size_voxels.array()).all();
}

bool LocalMap::inWindow(const Eigen::Vector3d& p) const { return inWindow(toIndex(p)); }

std::size_t LocalMap::storage(const Eigen::Vector3i& g) const {
  const Eigen::Vector3i& S = params_.size_voxels;
  return (static_cast<std::size_t>(positiveMod(g.x(), S.x())) * S.y() + positiveMod(g.y(), S.y())) * S.z() +
         positiveMod(g.z(), S.z());
}

Eigen::Vector3d LocalMap::center(const Eigen::Vector3i& g) const {
  return (g.cast<double>() + Eigen::Vector3d::Constant(0.5)) * params_.resolution_m;
}

void LocalMap::clearSlab(int axis, int from, int to) {
  const Eigen::Vector3i& S = params_.size_voxels;
  if (to - from >= S[axis]) {
    std::fill(logodds_.begin(), logodds_.end(), 0.0f);
    return;
  }
  for (int g = from; g < to; ++g) {
    const int s = positiveMod(g, S[axis]);
    for (int a = 0; a < S[(axis + 1) % 3]; ++a)
      for (int b = 0; b < S[(axis + 2) % 3]; ++b) {
        Eigen::Vector3i idx;
        idx[axis] = s;
        idx[(axis + 1) % 3] = a;
        idx[(axis + 2) % 3] = b;
        logodds_[(static_cast<std::size_t>(idx.x()) * S.y() + idx.y()) * S.z() + idx.z()] = 0.0f;
      }
  }
}

void LocalMap::recenter(const Eigen::Vector3d& p) {
  const Eigen::Vector3i& S = params_.size_voxels;
  const Eigen::Vector3d mid = 0.5 * (windowMin() + windowMax());
  if (centered_ && (p - mid).head<2>().norm() < params_.recenter_distance_m) return;
  centered_ = true;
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
  if (++frame_stamp_ == 0) {  // wrapped: forget old stamps
    std::fill(stamp_.begin(), stamp_.end(), 0);
    frame_stamp_ = 1;
  }
  // Stamps: 2k + 1 = end voxel of a ray this frame, 2k + 2 = already updated this frame.
  const std::uint32_t end_mark = 2 * frame_stamp_ + 1, done_mark = 2 * frame_stamp_ + 2;
  const auto& K = frame.intrinsics;
  const Eigen::Matrix3d& R = frame.T_world_camera.linear();
  const Eigen::Vector3d origin_w = frame.T_world_camera.translation();

  struct RayEnd {
    Eigen::Vector3d p;
    Eigen::Vector3i g;
    bool hit;
  };
  std::vector<RayEnd> ends;
  ends.reserve(4096);
  last_hits_.clear();
  const int stride = std::max(1, params_.pixel_stride);
  for (int v = stride / 2; v < K.height; v += stride) {
    for (int u = stride / 2; u < K.width; u += stride) {
      const std::uint16_t mm = frame.depth_mm.at(u, v);
      if (mm == 0) continue;  // no return: no information
      const double z = mm * 1e-3;
      const Eigen::Vector3d p = R * Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z) + origin_w;
      const Eigen::Vector3i g = toIndex(p);
      bool hit = true;
      for (const auto& box : exclude)
        if (box.contains(p)) hit = false;
      if (inWindow(g)) {
        const std::size_t s = storage(g);
        if (stamp_[s] == end_mark) continue;  // this voxel already ends a ray
        stamp_[s] = end_mark;
      }
      ends.push_back({p, g, hit});
    }
  }

  // Free space: every voxel a ray passes before its end voxel (Amanatides & Woo).
  const double r = params_.resolution_m;
  const Eigen::Vector3i g0 = toIndex(origin_w);
  for (const RayEnd& e : ends) {
    const Eigen::Vector3d d = e.p - origin_w;
    Eigen::Vector3i g = g0, step;
    Eigen::Vector3d t_max, t_delta;
    for (int a = 0; a < 3; ++a) {
      step[a] = d[a] > 0 ? 1 : (d[a] < 0 ? -1 : 0);
      const double boundary = (g[a] + (step[a] > 0 ? 1 : 0)) * r;
      t_max[a] = step[a] != 0 ? (boundary - origin_w[a]) / d[a] : std::numeric_limits<double>::infinity();
      t_delta[a] = step[a] != 0 ? r / std::abs(d[a]) : std::numeric_limits<double>::infinity();
    }
    const int max_steps = (e.g - g0).cwiseAbs().sum() + 1;
    for (int k = 0; k < max_steps && g != e.g; ++k) {
      if (inWindow(g)) {
        const std::size_t s = storage(g);
        if (stamp_[s] != end_mark && stamp_[s] != done_mark) {
          stamp_[s] = done_mark;
          logodds_[s] = std::max(params_.min_logodds, logodds_[s] + params_.miss_logodds);
        }
      }
      int a = 0;
      if (t_max[1] < t_max[a]) a = 1;
      if (t_max[2] < t_max[a]) a = 2;
      g[a] += step[a];
      t_max[a] += t_delta[a];
    }
  }
  // Obstacles: the end voxels, unless they belong to a moving object.
  for (const RayEnd& e : ends) {
    if (!inWindow(e.g)) continue;
    const std::size_t s = storage(e.g);
    if (e.hit) {
      logodds_[s] = std::min(params_.max_logodds, logodds_[s] + params_.hit_logodds);
      last_hits_.push_back(center(e.g));
    } else {
      logodds_[s] = std::max(params_.min_logodds, logodds_[s] + params_.miss_logodds);
    }
    stamp_[s] = done_mark;
  }
}

void LocalMap::clear(std::span<const geometry::Aabb> boxes) {
  for (const auto& b : boxes) {
    const Eigen::Vector3i lo = toIndex(b.min).cwiseMax(origin_);
    const Eigen::Vector3i hi = toIndex(b.max).cwiseMin(origin_ + params_.size_voxels - Eigen::Vector3i::Ones());
    for (int x = lo.x(); x <= hi.x(); ++x)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int z = lo.z(); z <= hi.z(); ++z) logodds_[storage({x, y, z})] = params_.min_logodds;
  }
}

bool LocalMap::isOccupied(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  return inWindow(g) && logodds_[storage(g)] > params_.occupied_logodds;
}

float LocalMap::logOdds(const Eigen::Vector3d& p) const {
  const Eigen::Vector3i g = toIndex(p);
  return inWindow(g) ? logodds_[storage(g)] : 0.0f;
}

std::vector<Eigen::Vector3d> LocalMap::occupiedVoxels() const {
  std::vector<Eigen::Vector3d> out;
  const Eigen::Vector3i& S = params_.size_voxels;
  for (int x = 0; x < S.x(); ++x)
    for (int y = 0; y < S.y(); ++y)
      for (int z = 0; z < S.z(); ++z) {
        const Eigen::Vector3i g = origin_ + Eigen::Vector3i(x, y, z);
        if (logodds_[storage(g)] > params_.occupied_logodds) out.push_back(center(g));
      }
  return out;
}

void LocalMap::updateDistanceField() {
  const Eigen::Vector3i& S = params_.size_voxels;
  const float cap = static_cast<float>(params_.distance_max_m / params_.resolution_m);
  const float cap2 = cap * cap;
  // Window-local layout: ((x * Sy) + y) * Sz + z, filled from the ring buffer.
  for (int x = 0; x < S.x(); ++x)
    for (int y = 0; y < S.y(); ++y) {
      float* row = distance_.data() + (static_cast<std::size_t>(x) * S.y() + y) * S.z();
      for (int z = 0; z < S.z(); ++z)
        row[z] = logodds_[storage(origin_ + Eigen::Vector3i(x, y, z))] > params_.occupied_logodds ? 0.0f : cap2;
    }
  const int n_max = S.maxCoeff();
  std::vector<float> d(static_cast<std::size_t>(n_max)), zb(static_cast<std::size_t>(n_max) + 1);
  // (z breakpoints need n + 1 entries.)
  std::vector<int> v(static_cast<std::size_t>(n_max));
  const std::size_t sz = static_cast<std::size_t>(S.z()), syz = static_cast<std::size_t>(S.y()) * sz;
  for (std::size_t xy = 0; xy < static_cast<std::size_t>(S.x()) * S.y(); ++xy)
    edt1d(distance_.data() + xy * sz, S.z(), 1, d, v, zb);
  for (int x = 0; x < S.x(); ++x)
    for (int z = 0; z < S.z(); ++z) edt1d(distance_.data() + x * syz + z, S.y(), sz, d, v, zb);
  for (int y = 0; y < S.y(); ++y)
    for (int z = 0; z < S.z(); ++z) edt1d(distance_.data() + y * sz + z, S.x(), syz, d, v, zb);
  const float r = static_cast<float>(params_.resolution_m);
  for (float& e : distance_) e = std::sqrt(std::min(e, cap2)) * r;
  distance_origin_ = origin_;
}

double LocalMap::distanceAtIndex(const Eigen::Vector3i& g) const {
  const Eigen::Vector3i& S = params_.size_voxels;
  const Eigen::Vector3i l = (g - distance_origin_).cwiseMax(Eigen::Vector3i::Zero()).cwiseMin(S - Eigen::Vector3i::Ones());
  return distance_[(static_cast<std::size_t>(l.x()) * S.y() + l.y()) * S.z() + l.z()];
}

double LocalMap::distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  const double r = params_.resolution_m;
  const Eigen::Vector3d c = p / r - Eigen::Vector3d::Constant(0.5);  // voxel centres at integers
  const Eigen::Vector3i base(floorDiv(c.x()), floorDiv(c.y()), floorDiv(c.z()));
  const Eigen::Vector3i l = base - distance_origin_;
  if ((l.array() < 0).any() || (l.array() + 1 >= params_.size_voxels.array()).any()) {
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
      return (a00 * (1 - f.y()) + a10 * f.y()) * (1 - f.z()) + (a01 * (1 - f.y()) + a11 * f.y()) * f.z();
    };
    const double dx = lerp2(v[1][0][0] - v[0][0][0], v[1][1][0] - v[0][1][0], v[1][0][1] - v[0][0][1],
                            v[1][1][1] - v[0][1][1]);
    const double dy = (v10 - v00) * (1 - f.z()) + (v11 - v01) * f.z();
    const double dz = v1 - v0;
    *gradient = Eigen::Vector3d(dx, dy, dz) / r;
  }
  return value;
}

}  // namespace sf::perception
