// SimDetector's realistic profile on synthetic masks: what cuts a box, a
// detector slower than the camera, misses where a real detector misses,
// errors that persist, and false people on pillars.

#include "planner_core/perception/sim_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace sf::perception {
namespace {

using Mask = sensor::Image<std::uint16_t>;

constexpr std::uint16_t kPerson = 2, kOther = 3;

// A 160 x 120 scene: a person (id 2) in columns u0..u0+19, rows 20..99 at 4 m,
// and optionally another object (id 3) right of it at `other_mm`.
struct Scene {
  Mask ids{160, 120}, depth{160, 120};
  std::vector<TruthClass> cls{TruthClass::kNone, TruthClass::kFloor, TruthClass::kPerson,
                              TruthClass::kStructure};
  explicit Scene(int u0 = 60, std::uint16_t other_mm = 0,
                 TruthClass other = TruthClass::kStructure) {
    cls[kOther] = other;
    for (int v = 0; v < 120; ++v)
      for (int u = 0; u < 160; ++u) {
        depth.at(u, v) = 6000;
        if (u >= u0 && u < u0 + 20 && v >= 20 && v < 100) {
          ids.at(u, v) = kPerson;
          depth.at(u, v) = 4000;
        }
        if (other_mm && u >= u0 + 20 && u < u0 + 40) {
          ids.at(u, v) = kOther;
          depth.at(u, v) = other_mm;
        }
      }
  }
  sensor::RgbdFrame frame(std::int64_t seq) const {
    sensor::RgbdFrame f;
    f.sequence = seq;
    f.intrinsics.width = 160;
    f.intrinsics.height = 120;
    f.depth_mm = depth;
    return f;
  }
};

SimDetector::TruthBox personBox(const Scene& s) {
  for (const auto& b : SimDetector::truthBoxes(s.ids, &s.depth, s.cls, 50, 16))
    if (b.id == kPerson) return b;
  ADD_FAILURE() << "the person has no box";
  return {};
}

TEST(SimDetectorTruth, AnEdgeIsCutByANearerObjectNotByOneBehind) {
  const auto free = personBox(Scene());
  EXPECT_FALSE(free.occluded);
  EXPECT_FALSE(free.at_border);

  const auto in_front = personBox(Scene(60, 2000));
  EXPECT_TRUE(in_front.occluded);
  EXPECT_TRUE(in_front.truncated[2]) << "the right edge is cut";
  EXPECT_FALSE(in_front.truncated[0]);
  EXPECT_FALSE(in_front.behind_person);

  EXPECT_FALSE(personBox(Scene(60, 5500)).occluded) << "an object behind does not cut";
  EXPECT_TRUE(personBox(Scene(60, 2000, TruthClass::kPerson)).behind_person);

  const auto at_border = personBox(Scene(0));
  EXPECT_TRUE(at_border.at_border);
  EXPECT_TRUE(at_border.truncated[0]);
}

TEST(SimDetectorRealistic, RunsOnEveryOtherFrameWithItsLatency) {
  const Scene s;
  SimDetectorParams p = realisticSimDetectorParams(3);
  p.miss_rate = 0;
  p.false_positives_per_frame = 0;
  SimDetector det(p);
  int runs = 0;
  for (std::int64_t k = 0; k < 40; ++k) {
    det.setGroundTruth(k, s.ids, s.depth, s.cls);
    const auto dets = det.detect(s.frame(k));
    EXPECT_EQ(!dets.empty(), k >= 2 && k % 2 == 0) << "frame " << k;
    EXPECT_EQ(det.deliversAt(k), k % 2 == 0);
    for (const auto& d : dets) EXPECT_EQ(d.frame_sequence, k - p.latency_frames);
    runs += !dets.empty();
  }
  EXPECT_EQ(runs, 19);
}

// The share of detector runs that miss the person (columns left of 80), over 3,000 runs.
double missShare(const Scene& s, const SimDetectorParams& p) {
  SimDetector det(p);
  int runs = 0, found = 0;
  for (std::int64_t k = 0; k < 6002; ++k) {
    det.setGroundTruth(k, s.ids, s.depth, s.cls);
    const auto dets = det.detect(s.frame(k));
    if (k < 2 || !det.deliversAt(k)) continue;
    ++runs;
    found += std::any_of(dets.begin(), dets.end(),
                         [](const Detection& d) { return d.box.u0 + d.box.u1 < 160.0f; });
  }
  return 1.0 - double(found) / runs;
}

TEST(SimDetectorRealistic, MissesCutPeopleMoreOftenAndPeopleBehindPeopleMost) {
  SimDetectorParams p = realisticSimDetectorParams(5);
  p.false_positives_per_frame = 0;
  p.persistent_fraction = 0;  // keep each box on its own person
  // 3.5 standard errors of a binomial share over 3,000 runs is at most 0.032.
  EXPECT_NEAR(missShare(Scene(), p), p.miss_rate, 0.02);
  EXPECT_NEAR(missShare(Scene(60, 2000), p), p.miss_rate + p.occluded_miss_rate, 0.032);
  EXPECT_NEAR(missShare(Scene(60, 2000, TruthClass::kPerson), p),
              p.miss_rate + p.behind_person_miss_rate, 0.032);
  EXPECT_NEAR(missShare(Scene(0), p), p.miss_rate + p.border_miss_rate, 0.032);
}

// Lag-one autocorrelation of the left edge's error over detector runs.
double leftEdgeAutocorrelation(const SimDetectorParams& p) {
  const Scene s;
  SimDetector det(p);
  std::vector<double> e;
  for (std::int64_t k = 0; k < 8000; ++k) {
    det.setGroundTruth(k, s.ids, s.depth, s.cls);
    for (const auto& d : det.detect(s.frame(k))) e.push_back(d.box.u0 - 60.0);
  }
  double mean = 0;
  for (double x : e) mean += x / e.size();
  double c0 = 0, c1 = 0;
  for (std::size_t i = 0; i + 1 < e.size(); ++i) {
    c0 += (e[i] - mean) * (e[i] - mean);
    c1 += (e[i] - mean) * (e[i + 1] - mean);
  }
  return c1 / c0;
}

TEST(SimDetectorRealistic, BoxErrorsPersistOverRunsWhereTheBasicProfilesDoNot) {
  SimDetectorParams realistic = realisticSimDetectorParams(7);
  realistic.miss_rate = realistic.false_positives_per_frame = 0;
  SimDetectorParams basic;
  basic.miss_rate = basic.false_positives_per_frame = 0;
  // rho = exp(-2 / 30) = 0.94 between runs for the persistent term, which
  // carries most of the variance.
  EXPECT_GT(leftEdgeAutocorrelation(realistic), 0.8);
  EXPECT_NEAR(leftEdgeAutocorrelation(basic), 0.0, 0.06);
}

TEST(SimDetectorRealistic, TakesAPillarForAPersonWhenToldTo) {
  Scene s(60, 3000, TruthClass::kLookalike);
  // No person: only the pillar (columns 80..99) is left.
  for (auto& id : s.ids.data)
    if (id == kPerson) id = 0;
  SimDetectorParams p;
  p.miss_rate = p.false_positives_per_frame = 0;
  p.latency_frames = 0;
  SimDetector honest(p);
  p.lookalike_start_rate = 1.0;
  p.lookalike_mean_frames = 1e6;
  SimDetector fooled(p);
  for (std::int64_t k = 0; k < 20; ++k) {
    honest.setGroundTruth(k, s.ids, s.depth, s.cls);
    fooled.setGroundTruth(k, s.ids, s.depth, s.cls);
    EXPECT_TRUE(honest.detect(s.frame(k)).empty());
    const auto dets = fooled.detect(s.frame(k));
    ASSERT_EQ(dets.size(), 1u);
    EXPECT_EQ(dets[0].class_id, kClassPerson);
    const float cu = 0.5f * (dets[0].box.u0 + dets[0].box.u1);
    EXPECT_NEAR(cu, 89.5f, 8.0f) << "on the pillar's columns";
    EXPECT_GT(dets[0].box.height(), 1.5f * dets[0].box.width()) << "person-shaped";
  }
}

}  // namespace
}  // namespace sf::perception
