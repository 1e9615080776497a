// SceneMemory's counting: one person followed by two tracks is one person, two
// people side by side are two.

#include "skills/scene_memory.hpp"
#include "planner_core/perception/tracker.hpp"
#include "skills/feedback.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

namespace sf::skills {
namespace {

using perception::Track;

Track track(int id, Eigen::Vector2d p, Eigen::Vector2d v, double t) {
  Track tr;
  tr.id = id;
  tr.status = perception::TrackStatus::kConfirmed;
  tr.class_id = 0;
  tr.kf = perception::ConstantVelocityKF::withState(
      perception::ConstantVelocityKF(perception::KalmanParams{}, p),
      (Eigen::Vector4d() << p, v).finished());
  tr.last_update_s = t;
  return tr;
}

// Feeds `walkers` (id, start position, velocity, first and last time seen) at 30 Hz.
struct Walk {
  int id;
  Eigen::Vector2d from, v;
  double t0, t1;
};
SceneMemory seen(const std::vector<Walk>& walkers, double until) {
  SceneMemory m;
  for (double t = 0; t <= until; t += 1.0 / 30) {
    std::vector<Track> tracks;
    for (const Walk& w : walkers)
      if (t >= w.t0 && t <= w.t1) tracks.push_back(track(w.id, w.from + w.v * (t - w.t0), w.v, t));
    m.update(tracks, t);
  }
  return m;
}

TEST(SceneMemory, ATrackThatPicksUpWhereAnotherWasHeadingIsTheSamePerson) {
  // Seen 0-3 s walking -x at 1 m/s, lost for 1 s, then a new track starts where
  // the walk led and follows the person 5 m further: one person.
  const SceneMemory m = seen({{1, {8, 0}, {-1, 0}, 0.0, 3.0}, {2, {4, 0}, {-1, 0}, 4.0, 9.0}}, 10);
  EXPECT_EQ(m.seenBetween(0, 0, 10).size(), 1u);
  // Starting 3 m off where the walk led (beyond 1 m + 0.5 m/s of gap): someone else.
  const SceneMemory other =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 3.0}, {2, {4, 3}, {-1, 0}, 4.0, 9.0}}, 10);
  EXPECT_EQ(other.seenBetween(0, 0, 10).size(), 2u);
}

TEST(SceneMemory, ASecondTrackOnTheSameSpotIsTheSamePersonButNeighboursAreTwo) {
  // A duplicate track starts on the person (0.1 m off) while the first is still seen.
  const SceneMemory dup =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 5.0}, {2, {5.1, 0.1}, {-1, 0}, 3.0, 7.0}}, 8);
  const auto one = dup.seenBetween(0, 0, 8);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0].last_seen_s, 7.0, 1.0 / 30);  // the object as last seen
  EXPECT_DOUBLE_EQ(one[0].first_seen_s, 0.0);
  // Two people walking side by side, 0.6 m apart, are two.
  const SceneMemory pair =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 5.0}, {2, {8, 0.6}, {-1, 0}, 0.0, 5.0}}, 6);
  EXPECT_EQ(pair.seenBetween(0, 0, 6).size(), 2u);
  // And one joining the other's side later, 0.6 m beside them, is two as well.
  const SceneMemory joined =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 5.0}, {2, {6, 0.6}, {-1, 0}, 2.0, 5.0}}, 6);
  EXPECT_EQ(joined.seenBetween(0, 0, 6).size(), 2u);
}

TEST(SceneMemory, ThreeWalkingAbreastAreThreeWhateverTheirLastVelocitySays) {
  // group_of_three, seed 4 of bench missions: three abreast, 0.7 m apart,
  // walking +x for 5 s, tracked all along; the middle one's filter ends with
  // 0.1 m/s across (they walked straight). Taken back 5 s, that velocity put
  // them 0.35 m from where the one beside them was first seen: "2 people".
  SceneMemory m;
  for (double t = 0; t <= 5.0; t += 1.0 / 30) {
    std::vector<Track> tracks;
    for (int k = 0; k < 3; ++k) {
      if (k != 1 && t < 0.1) continue;  // the middle one's track started first
      const Eigen::Vector2d at(3.2 + 1.1 * t, 0.7 * (k - 1));
      const Eigen::Vector2d v(1.1, k == 1 && t > 4.0 ? 0.1 : 0.0);
      tracks.push_back(track(k + 1, at, v, t));
    }
    m.update(tracks, t);
  }
  EXPECT_EQ(m.seenBetween(0, 0, 5).size(), 3u);
  EXPECT_EQ(m.mostBetween(0, 0, 5), 3);
}

TEST(SceneMemory, APersonWhoTurnedBackWhileUnseenIsOnePerson) {
  // Seen walking -x from x = 8 for 3 s (to x = 5), unseen for 4 s, during which
  // they walk to x = 3 and turn back; seen again from x = 4 walking +x. Where
  // their old velocity led (x = 1) is 3 m off: only the turn explains it.
  const SceneMemory m = seen({{1, {8, 0}, {-1, 0}, 0.0, 3.0}, {2, {4, 0}, {1, 0}, 7.0, 10.0}}, 11);
  EXPECT_EQ(m.seenBetween(0, 0, 11).size(), 1u);
  EXPECT_EQ(m.fewestBetween(0, 0, 11), 1);
  // Starting behind where the first was lost and walking toward it is not a
  // person who turned back: two (someone else coming), though as few as one
  // could have done it.
  const SceneMemory other =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 3.0}, {2, {8.5, 0}, {-1, 0}, 7.0, 10.0}}, 11);
  EXPECT_EQ(other.seenBetween(0, 0, 11).size(), 2u);
  EXPECT_EQ(other.fewestBetween(0, 0, 11), 1);
}

TEST(SceneMemory, ARunnerWhoTurnedBackWhileUnseenIsOnePerson) {
  // The runner scene's 2.5 m/s, to and fro: seen running -x from x = 7 for 2 s,
  // lost at x = 2, 0.5 m before their turn at x = 1.5; seen again 4 s later at
  // x = 11 running +x, 9 m from where they were lost. A walker turning back
  // reaches 1 m + 1.5 m/s x 4 s = 7 m; at the pace they were seen running,
  // 11 m. Then they turn again at x = 13.5 and run back: what counts is how
  // they went when first seen again (bench missions, runner, seeds 22 and 28:
  // "I see 2 people").
  const SceneMemory m = seen({{1, {7, 0}, {-2.5, 0}, 0.0, 2.0},
                              {2, {11, 0}, {2.5, 0}, 6.0, 7.0},
                              {2, {13.5, 0}, {-2.5, 0}, 7.05, 10.0}},
                             11);
  EXPECT_EQ(m.seenBetween(0, 0, 11).size(), 1u);
  // The same places at a walker's 1 m/s are two people: nobody walking that
  // pace covers the 10 m there and back in 4 s.
  const SceneMemory walkers =
      seen({{1, {4, 0}, {-1.0, 0}, 0.0, 2.0}, {2, {11, 0}, {1.0, 0}, 6.0, 8.0}}, 9);
  EXPECT_EQ(walkers.seenBetween(0, 0, 9).size(), 2u);
}

TEST(SceneMemory, AGroupThatWalkedOnTurnedAndCameBackIsTheSamePeople) {
  // group_of_three: three abreast (0.7 m apart) seen walking -x from x = 11.5
  // to 7.6, lost; they walk on to x = 2, turn, and are seen again 8 s later
  // at x = 5.7 coming back +x, 1.9 m short of where they were lost, walking
  // toward it (bench missions, seed 17: "I see 6 people").
  // Seen again 0.3 m to the right of their lines and in the other order: each
  // is the one whose line is nearest, not the first that would do (that took
  // the left one for the middle one, the middle one for the right one, and
  // left the right one over: 4).
  std::vector<Walk> walks;
  for (int k = 0; k < 3; ++k) {
    const double y = 0.7 * (k - 1);
    walks.push_back({k + 1, {11.5, y}, {-1.1, 0}, 0.1 * k, 3.5});
    walks.push_back({k + 11, {5.7, y - 0.3}, {1.1, 0}, 11.7 - 0.1 * k, 14.0});
  }
  EXPECT_EQ(seen(walks, 15).seenBetween(0, 0, 15).size(), 3u);
  // Coming back the same way but 2 m beside the line they walked: others.
  std::vector<Walk> beside = {{1, {11.5, 0}, {-1.1, 0}, 0.0, 3.5},
                              {2, {5.7, 2.0}, {1.1, 0}, 11.5, 14.0}};
  EXPECT_EQ(seen(beside, 15).seenBetween(0, 0, 15).size(), 2u);
}

TEST(SceneMemory, TheFewestPeopleIsAMinimumPathCoverCheckedByBruteForce) {
  // Five tracks; brute force over every way of grouping them into people
  // (each group's tracks in time order, consecutive ones never overlapping
  // and within reach at max_walk_mps) finds the fewest groups.
  const std::vector<Walk> walks = {{1, {0, 0}, {1, 0}, 0.0, 2.0},
                                   {2, {10, 0}, {-1, 0}, 1.0, 3.0},
                                   {3, {3, 0.5}, {0, 1}, 3.0, 4.0},
                                   {4, {20, 0}, {0, 1}, 4.0, 5.0},
                                   {5, {8, 0}, {1, 0}, 5.0, 6.0}};
  const SceneMemory m = seen(walks, 7);
  const int fewest = m.fewestBetween(0, 0, 7);
  const double reach = m.max_walk_mps, place = m.same_place_m;
  auto lastAt = [](const Walk& w) { return w.from + w.v * (w.t1 - w.t0); };
  // Labels 0..4 per track (group ids); count distinct labels of valid labellings.
  int best = 99;
  std::vector<int> label(walks.size(), 0);
  for (int code = 0; code < 3125; ++code) {
    int c = code;
    for (auto& l : label) l = c % 5, c /= 5;
    bool valid = true;
    for (std::size_t i = 0; i < walks.size() && valid; ++i)
      for (std::size_t j = i + 1; j < walks.size() && valid; ++j) {
        if (label[i] != label[j]) continue;
        // Within a group, j directly after i unless a track between them (in
        // time order: the walks are sorted) has the same label.
        bool direct = true;
        for (std::size_t k = i + 1; k < j; ++k) direct &= label[k] != label[i];
        if (!direct) continue;
        const double gap = walks[j].t0 - walks[i].t1;
        valid = gap >= 0 && (walks[j].from - lastAt(walks[i])).norm() <= place + reach * gap + 0.05;
      }
    if (valid)
      best = std::min(best, static_cast<int>(std::set<int>(label.begin(), label.end()).size()));
  }
  EXPECT_EQ(fewest, std::min(best, static_cast<int>(m.seenBetween(0, 0, 7).size())));
  EXPECT_LE(fewest, static_cast<int>(m.seenBetween(0, 0, 7).size()));
  EXPECT_GE(fewest, 2);  // tracks 1 and 2 overlap in time
}

TEST(SceneMemory, AGroupSeenAgainAfterAWhileWhereItCouldHaveWalkedIsTheSamePeople) {
  // Three abreast walk +x at 1 m/s, seen 0-4 s; 12 s later three tracks walk
  // back -x 6 m further on (they went to the end of their way and turned). The
  // likely count is three, as many as six; the fewest is three.
  std::vector<Walk> walks;
  for (int k = 0; k < 3; ++k) {
    const double y = 0.7 * k;
    walks.push_back({1 + k, {0, y}, {1, 0}, 0.0, 4.0});
    walks.push_back({4 + k, {10, y}, {-1, 0}, 16.0, 19.0});
  }
  const SceneMemory m = seen(walks, 20);
  const auto objects = m.seenBetween(0, 0, 20);
  ASSERT_EQ(objects.size(), 3u);
  for (const auto& o : objects) {
    EXPECT_DOUBLE_EQ(o.first_seen_s, 0.0);       // each one since first seen ...
    EXPECT_NEAR(o.last_seen_s, 19.0, 1.0 / 30);  // ... and as last seen
    EXPECT_NEAR(o.position_m.x(), 7.0, 0.05);
  }
  EXPECT_EQ(m.mostBetween(0, 0, 20), 6);
  EXPECT_EQ(m.everyoneBetween(0, 0, 20).size(), 6u);  // for a look that must miss nobody
  EXPECT_EQ(m.fewestBetween(0, 0, 20), 3);
  // Seen again where they could not have walked at their pace (1 m/s for 12 s
  // and the 1 m of a place: 30 m off): someone else.
  const SceneMemory far =
      seen({{1, {0, 0}, {1, 0}, 0.0, 4.0}, {2, {34, 0}, {-1, 0}, 16.0, 19.0}}, 20);
  EXPECT_EQ(far.seenBetween(0, 0, 20).size(), 2u);
  // Nor within the short gap, where the rules of walking on and turning back
  // decide: starting behind where they were lost, walking the same way, is
  // someone else coming.
  const SceneMemory soon =
      seen({{1, {8, 0}, {-1, 0}, 0.0, 3.0}, {2, {8.5, 0}, {-1, 0}, 7.0, 10.0}}, 11);
  EXPECT_EQ(soon.seenBetween(0, 0, 11).size(), 2u);
}

TEST(SceneMemory, TakingBackThoseSeenAgainIsAMinimumPathCoverCheckedByBruteForce) {
  // Six tracks, each pair either seen at the same time or short_gap_s or more
  // apart (so only the rule of being seen again joins them), at several paces.
  // Brute force over every grouping (consecutive tracks of a group within
  // reach at the faster pace of the two) finds the fewest groups; seenBetween
  // must say as many.
  const std::vector<Walk> walks = {
      {1, {0, 0}, {1, 0}, 0.0, 2.0},      {2, {10, 0}, {-1.5, 0}, 0.0, 2.0},
      {3, {14, 3}, {0, 0.5}, 14.0, 16.0}, {4, {-2, 1}, {0, -1}, 14.0, 16.0},
      {5, {40, 0}, {1, 0}, 30.0, 31.0},   {6, {3, 2}, {0.2, 0}, 30.0, 31.0}};
  const SceneMemory m = seen(walks, 32);
  auto lastAt = [](const Walk& w) { return w.from + w.v * (w.t1 - w.t0); };
  auto pace = [&](const Walk& a, const Walk& b) {
    return std::clamp(std::max(a.v.norm(), b.v.norm()), m.rejoin_min_pace_mps, m.max_walk_mps);
  };
  int best = 99;
  const int n = static_cast<int>(walks.size());
  std::vector<int> label(walks.size(), 0);
  int codes = 1;
  for (int k = 0; k < n; ++k) codes *= n;
  for (int code = 0; code < codes; ++code) {
    int c = code;
    for (auto& l : label) l = c % n, c /= n;
    bool valid = true;
    for (int i = 0; i < n && valid; ++i)
      for (int j = i + 1; j < n && valid; ++j) {
        if (label[i] != label[j]) continue;
        bool direct = true;
        for (int k = i + 1; k < j; ++k) direct &= label[k] != label[i];
        if (!direct) continue;
        const Walk& a = walks[static_cast<std::size_t>(i)];
        const Walk& b = walks[static_cast<std::size_t>(j)];
        const double gap = b.t0 - a.t1;
        valid = gap >= m.short_gap_s &&
                (b.from - lastAt(a)).norm() <= m.same_place_m + pace(a, b) * gap + 0.05;
      }
    if (valid)
      best = std::min(best, static_cast<int>(std::set<int>(label.begin(), label.end()).size()));
  }
  EXPECT_EQ(static_cast<int>(m.seenBetween(0, 0, 32).size()), best);
  EXPECT_EQ(m.mostBetween(0, 0, 32), 6);
  EXPECT_LT(best, 6);  // some are taken back
  EXPECT_GT(best, 2);  // not all: two tracks at a time, and one too far to reach
}

// A pillar caught at the edge of a detector's box, far beyond a person with no
// depth of their own (ObjectLifter.APersonOutOfDepthRangeIsNotTakenForThePillarBesideThem),
// is lifted as an object marked through a structure: the tracker follows it
// (the planner avoids whatever is there), the count leaves it out; a person
// some of whose lifts were marked (walking past the pillar) is still counted.
TEST(SceneMemory, WhatWasMeasuredMostlyThroughAStructureIsNotCounted) {
  auto object = [](Eigen::Vector2d p, bool through) {
    perception::Object3D o;
    o.centroid_world = Eigen::Vector3d(p.x(), p.y(), 0.9);
    o.box_world = {Eigen::Vector3d(p.x() - 0.2, p.y() - 0.2, 0.0),
                   Eigen::Vector3d(p.x() + 0.2, p.y() + 0.2, 1.8)};
    o.class_id = perception::kClassPerson;
    o.through_structure = through;
    return o;
  };
  perception::Tracker tracker;
  SceneMemory memory;
  const Eigen::Vector2d pillar(4.5, 2.0);
  int frame = 0;
  for (double t = 0.0; t < 6.0; t += 1.0 / 30, ++frame) {
    const Eigen::Vector2d walker(1.0 + 1.2 * t, -1.0);
    // The walker's lifts are marked one frame in three (passing the pillar).
    const std::vector<perception::Object3D> objects{object(pillar, true),
                                                    object(walker, frame % 3 == 0)};
    tracker.update(objects, t);
    memory.update(tracker.tracks(), t);
  }
  int confirmed = 0;
  for (const auto& tr : tracker.tracks())
    confirmed += tr.status == perception::TrackStatus::kConfirmed;
  ASSERT_EQ(confirmed, 2) << "both are tracked";
  const auto people = memory.seenBetween(perception::kClassPerson, 0.0, 6.0);
  ASSERT_EQ(people.size(), 1u);
  EXPECT_GT((people[0].position_m - pillar).norm(), 2.0) << "the one counted is the walker";
}

TEST(SceneMemory, AWalkerOnlyGlimpsedIsRememberedButNotCounted) {
  // Track 1 walks +y at 1.3 m/s, tentative (its velocity never certain), 6
  // frames; track 2 is tentative for 2 frames only; track 3 tentative and
  // standing. Only track 1 is a glimpse, and nobody is counted.
  SceneMemory m;
  auto tentative = [](int id, Eigen::Vector2d p, Eigen::Vector2d v, double t, int hits,
                      bool moving) {
    Track tr = track(id, p, v, t);
    tr.status = perception::TrackStatus::kTentative;
    tr.motion = moving ? perception::MotionState::kMoving : perception::MotionState::kUnknown;
    tr.hits = hits;
    return tr;
  };
  const Eigen::Vector2d v(0.0, 1.3);
  for (int k = 0; k < 6; ++k) {
    const double t = k / 30.0;
    std::vector<Track> tracks{tentative(1, Eigen::Vector2d(8, -3) + v * t, v, t, k + 1, true),
                              tentative(3, {2, 2}, {0, 0}, t, k + 1, false)};
    if (k < 2) tracks.push_back(tentative(2, {5, 0}, v, t, k + 1, true));
    m.update(tracks, t);
  }
  const auto glimpsed = m.glimpsedBetween(perception::kClassPerson, 0.0, 1.0);
  ASSERT_EQ(glimpsed.size(), 1u);
  EXPECT_EQ(glimpsed[0].track_id, 1);
  EXPECT_NEAR(glimpsed[0].position_m.y(), -3 + 1.3 * 5 / 30.0, 1e-9) << "where last seen";
  EXPECT_NEAR(glimpsed[0].velocity_mps.y(), 1.3, 1e-9);
  EXPECT_TRUE(m.seenBetween(perception::kClassPerson, 0.0, 1.0).empty());
  EXPECT_EQ(m.mostBetween(perception::kClassPerson, 0.0, 1.0), 0);
  EXPECT_EQ(m.fewestBetween(perception::kClassPerson, 0.0, 1.0), 0);
  EXPECT_EQ(m.walkways(perception::kClassPerson, 0.0).size(), 1u) << "where they walked";
  EXPECT_TRUE(m.glimpsedBetween(perception::kClassPerson, 0.5, 1.0).empty()) << "not since";
  // Confirmed later: a person seen, counted once, and no longer a glimpse.
  m.update({track(1, {8, -2}, v, 0.5)}, 0.5);
  EXPECT_TRUE(m.glimpsedBetween(perception::kClassPerson, 0.0, 1.0).empty());
  EXPECT_EQ(m.seenBetween(perception::kClassPerson, 0.0, 1.0).size(), 1u);
  // Tentative again after a reset, it stays the person seen, not a glimpse.
  m.update({tentative(1, {8, -1}, v, 0.6, 4, true)}, 0.6);
  EXPECT_TRUE(m.glimpsedBetween(perception::kClassPerson, 0.0, 1.0).empty());
  // A glimpse unseen for longer than glimpse_keep_s is forgotten.
  m.update({tentative(4, {1, 1}, v, 1.0, 4, true)}, 1.0);
  m.update({}, 1.0 + m.glimpse_keep_s - 1.0);
  EXPECT_EQ(m.glimpsedBetween(perception::kClassPerson, 0.0, 1e4).size(), 1u);
  m.update({}, 1.0 + m.glimpse_keep_s + 1.0);
  EXPECT_TRUE(m.glimpsedBetween(perception::kClassPerson, 0.0, 1e4).empty());
}

TEST(SceneMemory, AReportSaysTheCountWithItsDoubt) {
  using nlohmann::json;
  const json results = {
      {"sure", {{"count", 2}, {"count_min", 2}, {"count_max", 2}, {"objects", json::array()}}},
      {"fewer", {{"count", 2}, {"count_min", 1}, {"count_max", 2}}},
      {"more", {{"count", 3}, {"count_min", 3}, {"count_max", 6}}},
      {"old", {{"count", 4}}}};  // a result without the bounds (an earlier mission's)
  EXPECT_EQ(fillReport("{sure} / {fewer} / {more} / {old}", results),
            "2 / 2 (perhaps 1) / 3 (perhaps 6) / 4");
  EXPECT_EQ(
      fillReport("{more.count}, {more.count_min} to {more.count_max}; {old.count_max}", results),
      "3, 3 to 6; 4");
  EXPECT_EQ(fillReport("{sure.positions} {nobody}", results), "nowhere {nobody}");
}

}  // namespace
}  // namespace sf::skills
