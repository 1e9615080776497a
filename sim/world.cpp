#include "sim/world.hpp"

#include "planner_core/geometry/pose.hpp"
#include "planner_core/util/rng.hpp"

#include <algorithm>

namespace sf::sim {

namespace {

std::array<std::uint8_t, 3> classColor(ObjectClass c) {
  switch (c) {
    case ObjectClass::kFloor:
      return {128, 128, 124};
    case ObjectClass::kWall:
      return {214, 204, 182};
    case ObjectClass::kPillar:
      return {160, 164, 186};
    case ObjectClass::kBox:
      return {168, 118, 64};
    default:
      return {255, 0, 255};
  }
}

// Clothing colours for people, so that two pedestrians look different.
constexpr std::array<std::array<std::uint8_t, 3>, 6> kPersonColors = {
    {{200, 40, 40}, {40, 90, 200}, {40, 160, 70}, {220, 150, 30}, {140, 60, 170}, {30, 160, 170}}};

std::array<Eigen::Vector3d, 8> aabbCorners(const geometry::Aabb& b) {
  return {Eigen::Vector3d(b.min.x(), b.min.y(), b.min.z()),
          Eigen::Vector3d(b.max.x(), b.min.y(), b.min.z()),
          Eigen::Vector3d(b.max.x(), b.max.y(), b.min.z()),
          Eigen::Vector3d(b.min.x(), b.max.y(), b.min.z()),
          Eigen::Vector3d(b.min.x(), b.min.y(), b.max.z()),
          Eigen::Vector3d(b.max.x(), b.min.y(), b.max.z()),
          Eigen::Vector3d(b.max.x(), b.max.y(), b.max.z()),
          Eigen::Vector3d(b.min.x(), b.max.y(), b.max.z())};
}

// Person i's body: their own, else the scenario's, else drawn from the ranges.
BodyParams bodyOf(const Scenario& s, std::size_t i, std::uint64_t seed) {
  if (s.people[i].body) return *s.people[i].body;
  if (s.body) return *s.body;
  util::Rng rng(util::deriveSeed(seed, i, 21));
  const BodyRanges& r = s.body_ranges;
  BodyParams b;
  b.width_m = rng.uniform(r.width_min_m, r.width_max_m);
  b.depth_m = rng.uniform(r.depth_min_m, r.depth_max_m);
  b.height_m = rng.uniform(r.height_min_m, r.height_max_m);
  return b;
}

}  // namespace

World::World(Scenario scenario, std::uint64_t seed)
    : scenario_(std::move(scenario)),
      seed_(seed),
      quad_(scenario_.vehicle),
      odometry_(scenario_.pose_noise, scenario_.start.position_m, util::deriveSeed(seed, 0, 3)),
      renderer_(scenario_.camera, scenario_.depth_noise) {
  std::uint16_t next_id = 1;
  objects_.push_back({0, "sky", ObjectClass::kNone});
  objects_.push_back({next_id, "floor", ObjectClass::kFloor});
  appendBoxFaces(aabbCorners(scenario_.floor), next_id++, classColor(ObjectClass::kFloor),
                 static_faces_);
  for (const auto& o : scenario_.statics) {
    objects_.push_back({next_id, o.name, o.cls});
    appendBoxFaces(aabbCorners(o.box), next_id++, classColor(o.cls), static_faces_);
  }
  first_person_id_ = next_id;
  for (std::size_t i = 0; i < scenario_.people.size(); ++i) {
    objects_.push_back({next_id++, scenario_.people[i].name, ObjectClass::kPerson});
    paths_.emplace_back(scenario_.people[i], bodyOf(scenario_, i, seed));
  }
  QuadState s;
  s.position_m = scenario_.start.position_m;
  s.yaw_rad = scenario_.start.yaw_rad;
  quad_.reset(s);
  updatePeople();
}

void World::step(const Setpoint& sp, double dt_s) {
  const QuadState before = quad_.state();
  quad_.step(sp, dt_s);
  odometry_.step(before, quad_.state(), dt_s, visual_odometry_);
  time_s_ += dt_s;
  ++steps_;
  updatePeople();
}

QuadState World::estimatedState() const {
  return odometry_.estimate(quad_.state(), util::deriveSeed(seed_, steps_, 4));
}

void World::setTime(double t_s) {
  time_s_ = t_s;
  updatePeople();
}

void World::updatePeople() {
  people_now_.resize(paths_.size());
  for (std::size_t i = 0; i < paths_.size(); ++i) people_now_[i] = paths_[i].at(time_s_);
}

Clearance World::clearance() const {
  Clearance c;
  const Eigen::Vector3d p = quad_.state().position_m;
  const double r = scenario_.vehicle.radius_m;
  for (std::size_t i = 0; i < people_now_.size(); ++i) {
    const double d = geometry::distance(people_now_[i].body, p) - r;
    if (d < c.to_people_m) {
      c.to_people_m = d;
      c.nearest_person = static_cast<int>(i);
    }
  }
  for (const auto& o : scenario_.statics)
    c.to_static_m = std::min(c.to_static_m, geometry::distance(o.box, p) - r);
  return c;
}

Eigen::Isometry3d World::cameraPose() const {
  return geometry::forwardCameraPose(quad_.state().position_m, quad_.state().yaw_rad);
}

CameraCapture World::captureFrame() {
  CameraCapture c;
  captureFrame(c);
  return c;
}

void World::captureFrame(CameraCapture& out) {
  faces_.assign(static_faces_.begin(), static_faces_.end());
  for (std::size_t i = 0; i < people_now_.size(); ++i)
    appendBoxFaces(people_now_[i].body.corners(), personObjectId(i),
                   kPersonColors[i % kPersonColors.size()], faces_);

  const std::int64_t seq = sequence_++;
  const auto useq = static_cast<std::uint64_t>(seq);
  out.T_world_camera_true = cameraPose();
  renderer_.render(faces_, out.T_world_camera_true, util::deriveSeed(seed_, useq, 1),
                   render_buffer_);

  sensor::RgbdFrame& f = out.frame;
  f.sequence = seq;
  f.stamp_s = time_s_;
  f.intrinsics = renderer_.intrinsics();
  f.min_range_m = scenario_.camera.min_range_m;
  f.max_range_m = scenario_.camera.max_range_m;
  std::swap(f.depth_mm, render_buffer_.depth_mm);
  std::swap(f.rgb, render_buffer_.rgb);
  std::swap(out.object_id, render_buffer_.object_id);
  out.estimate = odometry_.estimate(quad_.state(), util::deriveSeed(seed_, useq, 2));
  f.T_world_camera = geometry::forwardCameraPose(out.estimate.position_m, out.estimate.yaw_rad);
}

}  // namespace sf::sim
