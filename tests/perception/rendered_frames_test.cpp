// Perception on frames rendered by the simulator: the detectors, 3D lifting
// against ground truth, and the map keeping people out.

#include "planner_core/geometry/pose.hpp"
#include "planner_core/perception/object_lifter.hpp"
#include "planner_core/perception/pipeline.hpp"
#include "planner_core/perception/sim_detector.hpp"
#include "planner_core/perception/udepth_detector.hpp"
#include "sim/world.hpp"

#include <gtest/gtest.h>

namespace sf::perception {
namespace {

sim::Scenario load(const std::string& name) {
  return sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/" + name);
}

std::vector<bool> personIds(const sim::World& w) {
  std::vector<bool> out(w.objects().size(), false);
  for (const auto& o : w.objects()) out[o.id] = o.cls == sim::ObjectClass::kPerson;
  return out;
}

TEST(SimDetector, BoxesFollowTheNoiseModel) {
  sim::World w(load("corridor.json"), 1);
  w.setTime(6.0);  // walker at x = 6, 5.5 m ahead
  const sim::CameraCapture truth_frame = w.captureFrame();
  const auto truth = SimDetector::trueBoxes(truth_frame.object_id, personIds(w), 150, 16);
  ASSERT_EQ(truth.size(), 1u);

  SimDetectorParams p;
  p.seed = 4;
  SimDetector det(p);
  int reported = 0, false_boxes = 0, frames = 0;
  double jitter_sq = 0;
  int jitter_n = 0;
  sensor::RgbdFrame f = truth_frame.frame;
  for (int k = 0; k < 4000; ++k) {
    f.sequence = k;
    det.setGroundTruth(k, truth_frame.object_id, personIds(w));
    const auto dets = det.detect(f);
    if (k == 0) {
      EXPECT_TRUE(dets.empty()) << "one frame of latency: nothing for the first frame";
      continue;
    }
    ++frames;
    for (const auto& d : dets) {
      EXPECT_EQ(d.frame_sequence, k - 1);
      EXPECT_EQ(d.class_id, kClassPerson);
      if (iou(d.box, truth[0]) > 0.5) {
        ++reported;
        for (float e : {d.box.u0 - truth[0].u0, d.box.v0 - truth[0].v0, d.box.u1 - truth[0].u1,
                        d.box.v1 - truth[0].v1}) {
          jitter_sq += e * e;
          ++jitter_n;
        }
      } else {
        ++false_boxes;
      }
    }
  }
  // Each within 3.5 standard errors over 3,999 frames: miss rate (binomial, se
  // 0.0034), edge jitter (~16,000 edges, se 0.017 px), false boxes (Poisson, se 0.0022).
  EXPECT_NEAR(1.0 - double(reported) / frames, p.miss_rate, 0.012);
  EXPECT_NEAR(std::sqrt(jitter_sq / jitter_n), p.edge_jitter_px, 0.06);
  EXPECT_NEAR(double(false_boxes) / frames, p.false_positives_per_frame, 0.008);
}

TEST(ObjectLifter, CentroidMatchesGroundTruth) {
  // Bodies drawn per seed from the human ranges: the lifter's 0.5 x 0.3 m
  // footprint is a prior, not the simulator's box.
  int lifted = 0;
  for (std::uint64_t seed = 2; seed <= 5; ++seed) {
    sim::World w(load("corridor.json"), seed);
    for (double t : {4.0, 6.0, 7.5, 8.5}) {  // the person 7 .. 3.5 m ahead
      w.setTime(t);
      const sim::CameraCapture cap = w.captureFrame();
      const auto boxes = SimDetector::trueBoxes(cap.object_id, personIds(w), 150, 16);
      if ((w.people()[0].position_m - w.uav().position_m.head<2>()).norm() > 6.0) {
        continue;  // beyond the depth range; lifting has nothing to work with
      }
      ASSERT_EQ(boxes.size(), 1u) << t;
      Detection d{boxes[0], kClassPerson, 0.9f, cap.frame.sequence};
      const auto o = liftDetection(d, cap.frame);
      ASSERT_TRUE(o.has_value()) << t;
      ++lifted;
      const sim::PersonState& truth = w.people()[0];
      EXPECT_NEAR((o->centroid_world.head<2>() - truth.position_m).norm(), 0.0, 0.08)
          << "seed " << seed << " t=" << t << " body " << truth.body.width_m << " x "
          << truth.body.length_m;
      EXPECT_NEAR(o->box_world.max.z(), truth.body.z_max_m, 0.1) << seed << " " << t;
      EXPECT_NEAR(o->box_world.min.z(), 0.0, 1e-9) << t;
    }
  }
  EXPECT_EQ(lifted, 12) << "three of the four times are in range, for each of four seeds";
}

TEST(ObjectLifter, APersonCutByTheImageBorderIsPlacedWhereTheyAre) {
  // The corridor's walker 2.5-4.5 m ahead, the camera turned so that they come
  // into view from either side a degree at a time: the box cut by the image
  // border holds only part of them. Completed on the hidden side, the centre
  // stays within 0.15 m of the truth as they come in; taken as the
  // visible part's, it moves across by the hidden part, which a tracker reads
  // as walking sideways at the speed the camera turns (docs/perception.md).
  LiftParams uncorrected;
  uncorrected.border_px = -100000;  // no box counts as cut
  double worst = 0.0, worst_uncorrected = 0.0;
  int cut = 0, slivers = 0;
  for (const double t : {7.0, 8.0, 9.0}) {
    sim::World w(load("corridor.json"), 2);
    w.setTime(t);
    const Eigen::Vector2d to = w.people()[0].position_m - w.uav().position_m.head<2>();
    const double bearing = std::atan2(to.y(), to.x());
    const double half = 0.5 * w.scenario().camera.hfov_deg * M_PI / 180.0;
    for (const double side : {-1.0, 1.0})
      for (int k = -6; k <= 10; ++k) {
        sim::QuadState s = w.uav();
        s.yaw_rad = bearing + side * (half + k * M_PI / 180.0);
        w.setUav(s);
        const sim::CameraCapture cap = w.captureFrame();
        const auto boxes = SimDetector::trueBoxes(cap.object_id, personIds(w), 150, 16);
        if (boxes.empty()) continue;
        const Detection d{boxes[0], kClassPerson, 0.9f, cap.frame.sequence};
        const auto o = liftDetection(d, cap.frame);
        const auto u = liftDetection(d, cap.frame, uncorrected);
        ASSERT_TRUE(u) << t << " " << side << " " << k;
        if (!o) {  // a sliver at the border: too little to place
          EXPECT_LT(u->visible_width_m, LiftParams{}.min_cut_width_m);
          ++slivers;
          continue;
        }
        const Eigen::Vector2d truth = w.people()[0].position_m;
        if (o->cut_by_border) {
          ++cut;
          worst = std::max(worst, (o->centroid_world.head<2>() - truth).norm());
        }
        EXPECT_FALSE(u->cut_by_border);
        const int border = LiftParams{}.border_px;
        if (d.box.u0 <= border || d.box.u1 >= cap.frame.intrinsics.width - 1 - border)
          worst_uncorrected =
              std::max(worst_uncorrected, (u->centroid_world.head<2>() - truth).norm());
      }
  }
  EXPECT_GT(cut, 12) << "people seen cut by the border, from both sides, at three ranges";
  EXPECT_GT(slivers, 0) << "and some only as a sliver, not lifted";
  EXPECT_LT(worst, 0.15) << "completed on the hidden side";
  EXPECT_GT(worst_uncorrected, 0.18) << "the visible part's centre is off by what is hidden";
  std::printf(
      "cut by the border: %d boxes (and %d slivers); worst centre error %.3f m completed, %.3f m "
      "not\n",
      cut, slivers, worst, worst_uncorrected);
}

TEST(ObjectLifter, IgnoresTheBackgroundInsideTheBox) {
  // A box twice as wide as the person: wall and floor behind must not pull the centroid.
  sim::World w(load("corridor.json"), 3);
  w.setTime(7.0);
  const sim::CameraCapture cap = w.captureFrame();
  auto box = SimDetector::trueBoxes(cap.object_id, personIds(w), 150, 16).at(0);
  const float grow = 0.5f * box.width();
  box.u0 -= grow;
  box.u1 += grow;
  const auto o = liftDetection({box, kClassPerson, 0.9f, cap.frame.sequence}, cap.frame);
  ASSERT_TRUE(o.has_value());
  EXPECT_NEAR((o->centroid_world.head<2>() - w.people()[0].position_m).norm(), 0.0, 0.1);
}

TEST(ObjectLifter, APersonOutOfDepthRangeIsNotTakenForThePillarBesideThem) {
  // Scene I: the crosser walks across the hall at x = 7.5, a pillar at x = 4.5
  // on their way. From x = 1 they are beyond the depth camera's range along its
  // axis (6 m); a detector's box jitters by a few pixels, so it catches a sliver
  // of the pillar, which lifted would be a person standing at the pillar: it is
  // marked as a structure through the box. From x = 2.5 they are in range and
  // must be lifted unmarked.
  sim::World w(load("scene1.json"), 1);
  auto isPillar = [&](std::uint16_t id) {
    return id < w.objects().size() && w.objects()[id].cls == sim::ObjectClass::kPillar;
  };
  // And from low down, as in a climb: below the box the pillar's foot is at
  // the floor, where the check below the box cannot tell it from the floor.
  const double cruise_z = w.uav().position_m.z();
  for (const double uav_z : {cruise_z, 0.05, 0.3, 0.6})
    for (const double uav_x : {1.0, 2.5}) {
      sim::QuadState s = w.uav();
      s.position_m.x() = uav_x;
      s.position_m.z() = uav_z;
      w.setUav(s);
      int caught_pillar = 0, lifted = 0, wrong = 0;
      for (double t = 0.0; t < 14.0; t += 0.1) {
        w.setTime(t);
        const sim::CameraCapture cap = w.captureFrame();
        const auto boxes = SimDetector::trueBoxes(cap.object_id, personIds(w), 150, 16);
        if (boxes.empty()) continue;
        const Eigen::Vector2d person = w.people()[0].position_m;
        const auto& K = cap.frame.intrinsics;
        for (const float grow : {2.0f, 4.0f, 6.0f}) {
          Box2D box = boxes[0];
          box.u0 -= grow;
          box.u1 += grow;
          box.v0 -= grow;
          box.v1 += grow;
          bool pillar = false;  // does the grown box hold some of a pillar?
          for (int v = std::max(0, int(box.v0)); v <= std::min(K.height - 1, int(box.v1)); ++v)
            for (int u = std::max(0, int(box.u0)); u <= std::min(K.width - 1, int(box.u1)); ++u)
              pillar |= isPillar(cap.object_id.at(u, v)) && cap.frame.depth_mm.at(u, v) != 0;
          caught_pillar += pillar;
          const Detection d{box, kClassPerson, 0.9f, cap.frame.sequence};
          const auto o = liftDetection(d, cap.frame);
          if (!o) continue;
          wrong += (o->centroid_world.head<2>() - person).norm() >= 0.5;
          if (o->through_structure) continue;
          ++lifted;
          EXPECT_LT((o->centroid_world.head<2>() - person).norm(), 0.5)
              << "UAV at x = " << uav_x << ", z = " << uav_z << ", t = " << t << ", box grown by "
              << grow << " px: lifted at (" << o->centroid_world.x() << ", "
              << o->centroid_world.y() << "), the person at (" << person.x() << ", " << person.y()
              << ")";
        }
      }
      if (uav_x < 2.0) {
        EXPECT_GT(caught_pillar, 5) << "the boxes must catch the pillar for this to mean anything";
        EXPECT_GT(wrong, 0) << "without the mark the pillar would be taken for the person";
      } else {
        EXPECT_GT(lifted, 20) << "the person in range is lifted, z = " << uav_z;
      }
    }
}

TEST(ObjectLifter, TheCheckForAStructureThroughTheBoxKeepsEveryPersonLiftedRight) {
  // Every scene with pillars, walls beside the way or people in groups, the UAV
  // at its start and 3 m on, looking ahead and 40 degrees to each side, people
  // at 40 times along their walks, boxes tight, cut into the body and grown by
  // a few pixels (a detector's boxes are neither):
  // no person the lifter puts in the right place is marked as a structure
  // through the box. (A box lifted as the person in front of its own is not
  // right.)
  int right = 0, refused = 0, structures = 0, wrong = 0;
  for (const char* name :
       {"scene1.json", "scene2.json", "pillar_hall.json", "behind_pillar.json",
        "group_of_three.json", "corridor_near_wall.json", "doorway.json", "side_corridor.json"}) {
    sim::World w(load(name), 2);
    // From the start's height and from low down, as in a climb or a landing.
    for (const double z : {w.scenario().start.position_m.z(), 0.1, 0.5})
      for (const double ahead : {0.0, 3.0})
        for (const double turn_deg : {-40.0, 0.0, 40.0}) {
          sim::QuadState s = w.uav();
          s.position_m = w.scenario().start.position_m +
                         Eigen::Vector3d(std::cos(w.scenario().start.yaw_rad),
                                         std::sin(w.scenario().start.yaw_rad), 0.0) *
                             ahead;
          s.position_m.z() = z;
          s.yaw_rad = w.scenario().start.yaw_rad + turn_deg * M_PI / 180.0;
          w.setUav(s);
          for (int k = 0; k < 40; ++k) {
            w.setTime(0.75 * k);
            const sim::CameraCapture cap = w.captureFrame();
            const auto ids = personIds(w);
            for (const Box2D& truth : SimDetector::trueBoxes(cap.object_id, ids, 150, 16)) {
              // Whose box: the person most of its pixels are.
              std::vector<int> pixels(w.people().size(), 0);
              for (int v = int(truth.v0); v <= int(truth.v1); ++v)
                for (int u = int(truth.u0); u <= int(truth.u1); ++u)
                  for (std::size_t i = 0; i < pixels.size(); ++i)
                    pixels[i] += cap.object_id.at(u, v) == w.personObjectId(i);
              const auto whose = static_cast<std::size_t>(
                  std::max_element(pixels.begin(), pixels.end()) - pixels.begin());
              // Each edge moved out by `px` pixels plus `share` of the box's size:
              // cut and grown by pixels, and cut by a sixth (the realistic
              // profile's errors, at two sigma).
              struct Change {
                float px, share;
              };
              for (const Change c : {Change{-8, 0}, Change{-4, 0}, Change{0, 0}, Change{3, 0},
                                     Change{0, -1.0f / 6}}) {
                Box2D box = truth;
                const float du = c.px + c.share * truth.width();
                const float dv = c.px + c.share * truth.height();
                box.u0 -= du;
                box.u1 += du;
                box.v0 -= dv;
                box.v1 += dv;
                const Detection d{box, kClassPerson, 0.9f, cap.frame.sequence};
                const auto u = liftDetection(d, cap.frame);
                if (!u) continue;
                const bool ok =
                    (u->centroid_world.head<2>() - w.people()[whose].position_m).norm() < 0.3;
                const bool kept = !u->through_structure;
                right += ok;
                refused += ok && !kept;
                structures += !ok && !kept;
                wrong += !ok;
              }
            }
          }
        }
  }
  EXPECT_GT(right, 500);
  EXPECT_EQ(refused, 0) << "of " << right << " people lifted right";
  EXPECT_GT(structures, 0) << "the check marks some wrong lifts, or it does nothing";
  RecordProperty("lifted_right", right);
  RecordProperty("structures_marked", structures);
  std::printf("lifted right %d, marked of those %d; lifted wrong %d, marked of those %d\n", right,
              refused, wrong, structures);
}

TEST(UDepthDetector, FindsThePersonInTheMiddleOfTheCorridor) {
  // Four seeds, four bodies drawn from the human ranges (none is the lifter's prior).
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    sim::World w(load("corridor.json"), seed);
    UDepthDetector det;
    int found = 0, frames = 0, spurious = 0;
    for (double t = 5.5; t < 8.5; t += 0.25) {
      w.setTime(t);
      const sim::CameraCapture cap = w.captureFrame();
      const auto truth = SimDetector::trueBoxes(cap.object_id, personIds(w), 150, 16);
      if (truth.empty()) continue;
      ++frames;
      for (const auto& d : det.detect(cap.frame)) {
        EXPECT_EQ(d.class_id, kClassUnknown);
        if (iou(d.box, truth[0]) > 0.5) {
          ++found;
        } else {
          ++spurious;
        }
      }
    }
    const auto& body = w.people()[0].body;
    ASSERT_GT(frames, 5);
    EXPECT_GE(found, frames - 1) << "seed " << seed << ", body " << body.width_m << " x "
                                 << body.length_m << " x " << body.z_max_m;
    EXPECT_EQ(spurious, 0) << "walls and floor are not obstacles of person size";
  }
}

TEST(UDepthDetector, SeparatesAPersonFromTheWallBesideThem) {
  // Paper Fig. 5-6: 0.5 m from the wall, a U-map's connected components merge
  // person and wall; the front profile cuts them at the depth step of the
  // person's edge and at the bend where the body's side meets the wall.
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    sim::World w(load("corridor_near_wall.json"), seed);
    UDepthDetector udepth;
    int frames = 0, found = 0;
    for (double t = 2.0; t < 8.5; t += 0.1) {
      w.setTime(t);
      // The UAV 1.2 m to the other side of the centreline, 2.5-5.5 m behind the walker.
      sim::QuadState q = w.uav();
      q.position_m =
          Eigen::Vector3d(w.people()[0].position_m.x() - 2.5 - 0.5 * (t - 2.0), -1.2, 1.2);
      w.setUav(q);
      const sim::CameraCapture cap = w.captureFrame();
      const auto truth = SimDetector::trueBoxes(cap.object_id, personIds(w), 300, 16);
      if (truth.empty() || truth[0].u0 <= 0 || truth[0].width() < 20)
        continue;  // cut by the border
      ++frames;
      for (const auto& d : udepth.detect(cap.frame))
        if (auto o = liftDetection(d, cap.frame))
          if ((o->centroid_world.head<2>() - w.people()[0].position_m).norm() < 0.3) {
            ++found;
            break;
          }
    }
    ASSERT_GT(frames, 30);
    EXPECT_GE(found, 0.9 * frames) << "seed " << seed;
  }
}

TEST(UDepthDetector, APillarIsNotAPersonAndAWallIsNot) {
  // Scene I's pillars (0.6 m square, 3 m tall) seen from 1.5-5 m: the
  // profile finds them, their height rules them out.
  sim::World w(load("scene1.json"), 1);
  UDepthDetector udepth;
  int pillar_views = 0;
  for (double x = -0.5; x < 3.0; x += 0.25) {
    sim::QuadState q = w.uav();
    q.position_m = Eigen::Vector3d(x, 2.2, 1.2);  // pillar_1 at x 4.2-4.8, y 1.9-2.5
    q.yaw_rad = 0.0;
    w.setUav(q);
    w.setTime(100.0);
    const sim::CameraCapture cap = w.captureFrame();
    for (const auto& d : udepth.detect(cap.frame)) {
      const auto o = liftDetection(d, cap.frame);
      ASSERT_TRUE(o);
      double nearest_person = 1e9;
      for (const auto& p : w.people())
        nearest_person =
            std::min(nearest_person, (o->centroid_world.head<2>() - p.position_m).norm());
      EXPECT_LT(nearest_person, 0.6) << "a detection at " << o->centroid_world.transpose()
                                     << " from x = " << x << " is no person";
    }
    for (const auto& c : udepth.lastCandidates())
      if (c.height_m > 2.05 && c.width_m > 0.4 && c.width_m < 1.0) ++pillar_views;
  }
  EXPECT_GT(pillar_views, 5) << "the pillar was seen as an object and ruled out by its height";
}

TEST(PerceptionPipeline, WalkingPersonLeavesNoTrailAndWallsStay) {
  auto run = [](bool keep_people_out) {
    const sim::Scenario s = load("corridor.json");
    sim::World w(s, 5);
    PerceptionParams params;
    params.use_global_map = false;
    if (!keep_people_out)
      params.exclusion_margin_m = -10.0;  // boxes turned inside out: nothing excluded
    SimDetectorParams dp;
    dp.seed = 5;
    auto det = std::make_unique<SimDetector>(dp);
    SimDetector* sim_det = det.get();
    PerceptionPipeline pipeline(params, std::move(det));
    const auto ids = personIds(w);
    sim::CameraCapture cap;
    // The UAV hovers at the start looking down the corridor while the walker
    // comes from x = 12 to x = 3.5 (t = 0 .. 8.5 s).
    for (int k = 0; k < 255; ++k) {
      w.step(sim::Setpoint::hover(s.start.position_m, 0.0), 1.0 / 30);
      w.captureFrame(cap);
      sim_det->setGroundTruth(cap.frame.sequence, cap.object_id, ids);
      pipeline.process(cap.frame);
    }
    const LocalMap& map = pipeline.localMap();
    int trail = 0, wall = 0;
    // Where the walker has been (x 4.5 .. 6, in range and now empty), at body height.
    for (double x = 4.5; x <= 6.0; x += 0.1)
      for (double y = -0.3; y <= 0.3; y += 0.1)
        for (double z = 0.3; z <= 1.6; z += 0.1) trail += map.isOccupied({x, y, z});
    // The north wall's face over the same stretch.
    for (double x = 4.5; x <= 6.0; x += 0.1)
      for (double z = 0.3; z <= 1.6; z += 0.1) wall += map.isOccupied({x, 2.05, z});
    return std::make_pair(trail, wall);
  };
  const auto [trail, wall] = run(true);
  EXPECT_EQ(trail, 0) << "people leave no occupied voxels behind";
  EXPECT_GT(wall, 100) << "the wall stays in the map";
  const auto [trail_without, wall_without] = run(false);
  EXPECT_GT(trail_without, 20) << "control: without exclusion the person does leave voxels";
  (void)wall_without;
}

// A detector that reports the same person box in every frame (by default in
// the middle of the image).
class FixedBoxDetector final : public Detector {
 public:
  explicit FixedBoxDetector(Box2D box = {70, 40, 90, 80}) : box_(box) {}
  std::vector<Detection> detect(const sensor::RgbdFrame& f) override {
    return {{box_, kClassPerson, 0.9f, f.sequence}};
  }
  std::string_view name() const override { return "FixedBoxDetector"; }

 private:
  Box2D box_;
};

// A wall at depth `wall`, and a body at depth `body` filling the fixed box,
// the camera at the origin looking along +x.
sensor::RgbdFrame wallFrame(double wall, double body, std::int64_t seq) {
  sensor::RgbdFrame f;
  f.sequence = seq;
  f.stamp_s = seq / 30.0;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(160, 120, geometry::deg2rad(87), geometry::deg2rad(58));
  auto mm = [](double d) { return static_cast<std::uint16_t>(std::lround(d * 1000)); };
  f.depth_mm = sensor::DepthImageMm(160, 120, 1, mm(wall));
  for (int v = 40; v <= 80; ++v)
    for (int u = 70; u <= 90; ++u) f.depth_mm.at(u, v) = mm(body);
  f.T_world_camera = geometry::forwardCameraPose(Eigen::Vector3d(0, 0, 1.2), 0.0);
  return f;
}

TEST(PerceptionPipeline, APersonMeasuredThroughAWallIsDropped) {
  PerceptionParams params;
  params.use_global_map = false;
  params.local_map.pixel_stride = 1;
  PerceptionPipeline pipeline(params, std::make_unique<FixedBoxDetector>());
  // A wall at 2.6 m, seen for 40 frames with the box on it: the wall goes on
  // above and below the box, so what is tracked there is a structure, not a
  // person (and it is in the map).
  std::int64_t k = 0;
  for (; k < 40; ++k) pipeline.process(wallFrame(2.6, 2.6, k));
  ASSERT_FALSE(pipeline.tracker().tracks().empty());
  for (const Track& t : pipeline.tracker().tracks()) EXPECT_TRUE(t.mostlyThroughStructure());
  // Then, in the box, a person standing 0.6 m in front of it: kept, a person.
  for (; k < 80; ++k) pipeline.process(wallFrame(2.6, 2.0, k));
  ASSERT_EQ(pipeline.tracker().tracks().size(), 1u);
  EXPECT_FALSE(pipeline.tracker().tracks()[0].mostlyThroughStructure());
  EXPECT_EQ(pipeline.droppedTracks(), 0);
  // Now the depth in the box reads 5 m while the map still holds the wall (a
  // reading through an edge): a person measured there is impossible.
  for (int n = 0; n < 3; ++n, ++k) pipeline.process(wallFrame(2.6, 5.0, k));
  EXPECT_GT(pipeline.droppedTracks(), 0);
  for (const Track& t : pipeline.tracker().tracks())
    EXPECT_LT(t.positionAt(k / 30.0).x(), 2.5) << "no track stays behind the wall";

  params.drop_tracks_behind_walls = false;  // the rule is what drops it
  PerceptionPipeline without(params, std::make_unique<FixedBoxDetector>());
  for (std::int64_t j = 0; j < 40; ++j) without.process(wallFrame(2.6, 2.6, j));
  for (std::int64_t j = 40; j < 80; ++j) without.process(wallFrame(2.6, 2.0, j));
  ASSERT_EQ(without.tracker().tracks().size(), 1u);
  for (std::int64_t j = 80; j < 83; ++j) without.process(wallFrame(2.6, 5.0, j));
  EXPECT_EQ(without.droppedTracks(), 0);
}

// The camera at 1.2 m looking along +x at a floor and, 2.5 m ahead, a column
// filling the columns of the box u 72-88, v 40-111 (its foot at the floor): a
// pillar to the top of the image (`pillar`), or a body whose top is the box's
// (air above it).
sensor::RgbdFrame columnFrame(bool pillar, std::int64_t seq) {
  sensor::RgbdFrame f;
  f.sequence = seq;
  f.stamp_s = seq / 30.0;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(160, 120, geometry::deg2rad(87), geometry::deg2rad(58));
  const auto& K = f.intrinsics;
  auto mm = [](double d) { return static_cast<std::uint16_t>(std::lround(d * 1000)); };
  f.depth_mm = sensor::DepthImageMm(160, 120, 1, 0);
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) {
      const double floor = v > K.cy ? 1.2 * K.fy / (v - K.cy) : 1e9;
      double d = floor;
      if (u >= 72 && u <= 88 && (pillar || v >= 40)) d = std::min(d, 2.5);
      if (d < 6.0) f.depth_mm.at(u, v) = mm(d);
    }
  f.T_world_camera = geometry::forwardCameraPose(Eigen::Vector3d(0, 0, 1.2), 0.0);
  return f;
}

TEST(PerceptionPipeline, APillarRisingFromABoxAtTheFloorIsStructureNotAPerson) {
  // The box stands on the floor, where the lifter's own check cannot tell a
  // pillar's foot from a person's feet; above its top the pillar goes on, and
  // nothing stands on a person's head.
  auto run = [](bool pillar, bool check) {
    PerceptionParams params;
    params.use_global_map = false;
    params.local_map.pixel_stride = 1;
    params.structure_above_check = check;
    PerceptionPipeline pipeline(params, std::make_unique<FixedBoxDetector>(Box2D{72, 40, 88, 111}));
    for (std::int64_t k = 0; k < 30; ++k) pipeline.process(columnFrame(pillar, k));
    EXPECT_EQ(pipeline.tracker().tracks().size(), 1u);
    const bool structure = !pipeline.tracker().tracks().empty() &&
                           pipeline.tracker().tracks()[0].mostlyThroughStructure();
    // Standing, a structure is the map's: not among the tracks the planner
    // predicts and avoids (the pillar's face is in the map).
    EXPECT_EQ(pipeline.dynamicTracks().empty(), structure);
    if (structure) EXPECT_TRUE(pipeline.localMap().isOccupied({2.55, 0.0, 1.0}));
    return structure;
  };
  EXPECT_TRUE(run(/*pillar=*/true, /*check=*/true)) << "a pillar taken for a person";
  EXPECT_FALSE(run(/*pillar=*/false, /*check=*/true)) << "a person with air above the head";
  EXPECT_FALSE(run(/*pillar=*/true, /*check=*/false)) << "control: the lifter alone passes it";
}

}  // namespace
}  // namespace sf::perception
