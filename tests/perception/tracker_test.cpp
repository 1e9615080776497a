#include "planner_core/perception/tracker.hpp"

#include <gtest/gtest.h>

namespace sf::perception {
namespace {

Object3D at(double x, double y) {
  Object3D o;
  o.centroid_world = Eigen::Vector3d(x, y, 0.9);
  o.box_world = {Eigen::Vector3d(x - 0.25, y - 0.25, 0), Eigen::Vector3d(x + 0.25, y + 0.25, 1.75)};
  o.class_id = kClassPerson;
  return o;
}

const Track* find(const Tracker& t, int id) {
  for (const auto& tr : t.tracks())
    if (tr.id == id) return &tr;
  return nullptr;
}

constexpr double kDt = 1.0 / 30;

TEST(Tracker, TwoCrossingPeopleKeepTheirIds) {
  Tracker tracker;
  // A walks +x along y = 0, B walks -x along y = 0.6: they pass each other.
  int id_a = -1, id_b = -1;
  for (int k = 0; k < 150; ++k) {
    const double t = k * kDt;
    const Object3D objs[] = {at(0 + 1.2 * t, 0), at(5 - 1.2 * t, 0.6)};
    tracker.update(objs, t);
    if (k == 0) {
      id_a = tracker.lastAssignment()[0];
      id_b = tracker.lastAssignment()[1];
    }
    ASSERT_EQ(tracker.lastAssignment()[0], id_a) << "frame " << k;
    ASSERT_EQ(tracker.lastAssignment()[1], id_b) << "frame " << k;
  }
  EXPECT_EQ(tracker.tracks().size(), 2u);
  EXPECT_NEAR(find(tracker, id_a)->kf.velocity().x(), 1.2, 1e-3);
  EXPECT_NEAR(find(tracker, id_b)->kf.velocity().x(), -1.2, 1e-3);
  EXPECT_TRUE(find(tracker, id_a)->isMoving());
}

TEST(Tracker, LifecycleTentativeConfirmedLostDeleted) {
  TrackerParams p;
  Tracker tracker(p);
  tracker.update(std::vector<Object3D>{at(1, 1)}, 0.0);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  const int id = tracker.tracks()[0].id;
  EXPECT_EQ(tracker.tracks()[0].status, TrackStatus::kTentative);
  int k = 1;
  for (; k < 60 && find(tracker, id)->status == TrackStatus::kTentative; ++k)
    tracker.update(std::vector<Object3D>{at(1, 1)}, k * kDt);
  EXPECT_EQ(find(tracker, id)->status, TrackStatus::kConfirmed);
  EXPECT_GE(find(tracker, id)->hits, p.confirm_hits);
  // Standing still: static, after motion_frames updates below v_d.
  for (int j = 0; j < 30; ++j, ++k) tracker.update(std::vector<Object3D>{at(1, 1)}, k * kDt);
  EXPECT_EQ(find(tracker, id)->motion, MotionState::kStatic);
  // Unseen: lost after lost_after_s, forgotten after delete_after_s.
  const double last = (k - 1) * kDt;
  tracker.update({}, last + p.lost_after_s + 0.01);
  ASSERT_NE(find(tracker, id), nullptr);
  EXPECT_EQ(find(tracker, id)->status, TrackStatus::kLost);
  tracker.update({}, last + p.delete_after_s + 0.01);
  EXPECT_EQ(find(tracker, id), nullptr);
}

TEST(Tracker, SeenAgainALostTrackIsConfirmedWithItsId) {
  Tracker tracker;
  int k = 0;
  for (; k < 30; ++k) tracker.update(std::vector<Object3D>{at(0.5 * k * kDt, 0)}, k * kDt);
  const int id = tracker.tracks()[0].id;
  const double t_back = k * kDt + 0.5;  // half a second unseen, walking on
  tracker.update({}, t_back - 0.1);
  EXPECT_EQ(find(tracker, id)->status, TrackStatus::kLost);
  tracker.update(std::vector<Object3D>{at(0.5 * t_back, 0)}, t_back);
  EXPECT_EQ(tracker.lastAssignment()[0], id);
  EXPECT_EQ(find(tracker, id)->status, TrackStatus::kConfirmed);
}

TEST(Tracker, TentativeFalseDetectionIsDropped) {
  Tracker tracker;
  tracker.update(std::vector<Object3D>{at(3, 3)}, 0.0);
  for (int k = 1; k < 20; ++k) tracker.update({}, k * kDt);
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(Tracker, LargeInnovationResetsTheTrack) {
  Tracker tracker;
  int k = 0;
  for (; k < 60; ++k) tracker.update(std::vector<Object3D>{at(2, 0)}, k * kDt);
  const int id = tracker.tracks()[0].id;
  // 0.8 m away: inside the association gate, far outside the filter's belief.
  tracker.update(std::vector<Object3D>{at(2.8, 0)}, k * kDt);
  const Track* t = find(tracker, id);
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->resets, 1);
  EXPECT_EQ(t->status, TrackStatus::kTentative);
  EXPECT_NEAR(t->kf.position().x(), 2.8, 1e-9);  // restarted at the measurement
}

// A walker who turns round while the camera misses them (corridor, seed 18:
// lost beside the vehicle at the end of their walk, then walking after it):
// found again within the gate but far from where walking on would have put
// them. A moving person's filter starts again, and they stay a person known
// to be here: confirmed and moving at every frame, never a tentative track
// the heading and the planner's caution pass over; their new way is
// measured within half a second. (Something still that jumps is
// LargeInnovationResetsTheTrack: tentative again.)
TEST(Tracker, AWalkerWhoTurnsRoundUnseenStaysConfirmed) {
  Tracker tracker;
  double t = 0.0;
  for (int k = 0; k < 60; ++k, t += kDt)  // 2 s walking +x at 1.2 m/s
    tracker.update(std::vector<Object3D>{at(1.2 * t, 0)}, t);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  const int id = tracker.tracks()[0].id;
  ASSERT_TRUE(find(tracker, id)->isMoving());
  const double turn_at = t + 0.3, x_turn = 1.2 * turn_at;
  for (int k = 0; k < 18; ++k, t += kDt) tracker.update({}, t);  // unseen 0.6 s; turns at 0.3 s
  auto x_of = [&](double at_s) { return x_turn - 1.2 * (at_s - turn_at); };
  for (int k = 0; k < 15; ++k, t += kDt) {
    tracker.update(std::vector<Object3D>{at(x_of(t), 0)}, t);
    ASSERT_EQ(tracker.lastAssignment()[0], id) << "frame " << k;
    const Track* tr = find(tracker, id);
    EXPECT_EQ(tr->status, TrackStatus::kConfirmed) << "frame " << k;
    EXPECT_TRUE(tr->isMoving()) << "frame " << k;
  }
  const Track* tr = find(tracker, id);
  EXPECT_EQ(tr->resets, 1);
  EXPECT_LT(tr->kf.velocity().x(), -0.6);
}

TEST(Tracker, BeyondTheGateStartsANewTrack) {
  Tracker tracker;
  tracker.update(std::vector<Object3D>{at(0, 0)}, 0.0);
  tracker.update(std::vector<Object3D>{at(3, 0)}, kDt);
  EXPECT_EQ(tracker.tracks().size(), 2u);
}

TEST(Tracker, OnePersonUnderTwoIdsBecomesOne) {
  // A walker at 1.2 m/s; for one frame a second box 0.3 m off starts a
  // second track on the same body. No two bodies are that close: one track
  // stays, the one with the history.
  Tracker tracker;
  double t = 0;
  for (int k = 0; k < 30; ++k, t += kDt) {
    const Object3D o[] = {at(1.2 * t, 0)};
    tracker.update(o, t);
  }
  // Two boxes on the one person for a frame (a false second box 0.3 m off).
  const Object3D two[] = {at(1.2 * t, 0), at(1.2 * t + 0.3, 0.0)};
  tracker.update(two, t);
  ASSERT_EQ(tracker.tracks().size(), 1u) << "merged at once";
  const int kept = tracker.tracks()[0].id;
  EXPECT_EQ(tracker.tracks()[0].hits, 31);
  t += kDt;
  for (int k = 0; k < 10; ++k, t += kDt) {
    const Object3D o[] = {at(1.2 * t, 0)};
    tracker.update(o, t);
  }
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].id, kept);

  // Two people walking side by side 0.6 m apart stay two.
  Tracker pair;
  for (int k = 0; k < 60; ++k) {
    const double tk = k * kDt;
    const Object3D o[] = {at(1.2 * tk, 0), at(1.2 * tk, 0.6)};
    pair.update(o, tk);
  }
  EXPECT_EQ(pair.tracks().size(), 2u);

  // Two people passing each other closely (0.35 m, opposite ways) stay two.
  Tracker passing;
  for (int k = 0; k < 150; ++k) {
    const double tk = k * kDt;
    const Object3D o[] = {at(1.2 * tk, 0), at(5 - 1.2 * tk, 0.35)};
    passing.update(o, tk);
    ASSERT_EQ(passing.tracks().size(), 2u) << "frame " << k;
  }
}

TEST(Tracker, AGroupWalkingAbreastStaysThreePeopleWhenOneIsMissed) {
  // Three people in step, 0.65 m apart (the group_of_three scene), seen
  // together for a second; then for a few frames the camera misses the one on
  // the left (the edge of the view, or hidden by the middle one). Their
  // neighbour, measured, is nearer than a lost person's duplicate distance to
  // where they would be, walking alike: still two people, since both were
  // once measured in the same frame. Merging them lost the group's member.
  Tracker tracker;
  double t = 0.0;
  auto group = [&](bool left_seen) {
    std::vector<Object3D> o = {at(5.0 - 1.1 * t, 0.0), at(5.0 - 1.1 * t, -0.65)};
    if (left_seen) o.push_back(at(5.0 - 1.1 * t, 0.65));
    tracker.update(o, t);
    t += kDt;
  };
  for (int k = 0; k < 30; ++k) group(true);
  ASSERT_EQ(tracker.tracks().size(), 3u);
  for (int k = 0; k < 6; ++k) {
    group(false);
    ASSERT_EQ(tracker.tracks().size(), 3u) << "frame " << k << " of the miss";
  }
  for (int k = 0; k < 10; ++k) group(true);
  EXPECT_EQ(tracker.tracks().size(), 3u);
  for (const Track& tr : tracker.tracks()) EXPECT_EQ(tr.status, TrackStatus::kConfirmed);
}

}  // namespace
}  // namespace sf::perception
