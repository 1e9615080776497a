// The flight loop: the one owner of the vehicle. Commands run on its thread in
// the order sent, their results and exceptions come back to the caller, an
// urgent command (the emergency stop) goes before every queued one, and a
// snapshot published after a command already shows what it did.

#include "server/agent/flight_loop.hpp"
#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

namespace sf::server {
namespace {

sim::Scenario emptyCorridor() {
  sim::Scenario s =
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
  s.people.clear();
  return s;
}

/// Waits (on events, with a generous bound) until `done` holds.
bool eventually(const std::function<bool()>& done) {
  for (int i = 0; i < 60000 && !done(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return done();
}

TEST(FlightLoop, CommandsRunOnTheLoopThreadInOrderAndReturnTheirResults) {
  FlightLoop loop(emptyCorridor(), {}, {}, 20.0);
  loop.start();
  const auto caller = std::this_thread::get_id();
  std::vector<int> order;
  for (int i = 0; i < 5; ++i) {
    const int got = loop.call([&, i](FlightLoop::Flight&) {
      EXPECT_NE(std::this_thread::get_id(), caller);
      order.push_back(i);
      return i * i;
    });
    EXPECT_EQ(got, i * i);
  }
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
  // What a command throws reaches its caller; the loop flies on.
  EXPECT_THROW(loop.call([](FlightLoop::Flight&) -> int { throw std::runtime_error("bad"); }),
               std::runtime_error);
  const double t0 = loop.snapshot()->t_s;
  ASSERT_TRUE(eventually([&] { return loop.snapshot()->t_s > t0 + 1.0; }));
  loop.stop();
  // Stopped: a command runs on the caller's thread.
  loop.call([&](FlightLoop::Flight&) { EXPECT_EQ(std::this_thread::get_id(), caller); });
}

TEST(FlightLoop, AnUrgentCommandGoesBeforeEveryQueuedOne) {
  FlightLoop loop(emptyCorridor(), {}, {}, 20.0);
  loop.start();
  std::mutex m;
  std::condition_variable cv;
  bool release = false;
  std::atomic<bool> holding{false};
  std::vector<std::string> order;
  // Hold the loop in a command while others queue up behind it.
  std::thread holder([&] {
    loop.call([&](FlightLoop::Flight&) {
      holding = true;
      std::unique_lock lk(m);
      cv.wait(lk, [&] { return release; });
      order.push_back("holder");
    });
  });
  // (EXPECT, not ASSERT: the threads are released and joined below either way.)
  EXPECT_TRUE(eventually([&] { return holding.load(); }));
  std::vector<std::thread> normal;
  for (int i = 0; i < 3; ++i) {
    normal.emplace_back([&, i] {
      loop.call([&, i](FlightLoop::Flight&) { order.push_back("normal" + std::to_string(i)); });
    });
    EXPECT_TRUE(eventually([&] { return loop.queued() == static_cast<std::size_t>(i + 1); }));
  }
  std::thread urgent([&] {
    loop.call(
        [&](FlightLoop::Flight& f) {
          f.exec.emergencyStop();
          order.push_back("estop");
        },
        /*urgent=*/true);
  });
  EXPECT_TRUE(eventually([&] { return loop.queued() == 4; }));
  {
    std::lock_guard lk(m);
    release = true;
  }
  cv.notify_all();
  holder.join();
  urgent.join();
  for (auto& t : normal) t.join();
  ASSERT_EQ(order.size(), 5u);
  EXPECT_EQ(order[0], "holder");
  EXPECT_EQ(order[1], "estop");
  EXPECT_EQ(order[2], "normal0");
  EXPECT_EQ(order[4], "normal2");
}

TEST(FlightLoop, TheSnapshotAfterACommandShowsWhatItDid) {
  FlightLoop loop(emptyCorridor(), {}, {}, 20.0);
  loop.start();
  EXPECT_FALSE(loop.snapshot()->running);
  const bool started = loop.call([](FlightLoop::Flight& f) {
    const auto r = skills::validateScript(
        nlohmann::json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"}]})"), f.exec.world(),
        f.exec.snapshot());
    return r.ok() && f.exec.start("m-1", r.steps);
  });
  ASSERT_TRUE(started);
  const auto snap = loop.snapshot();
  EXPECT_TRUE(snap->running);
  EXPECT_EQ(snap->mission_id, "m-1");
  EXPECT_EQ(snap->telemetry["mission"]["id"], "m-1");
  // And it flies: the mission ends in simulated time.
  ASSERT_TRUE(eventually([&] { return !loop.snapshot()->running; }));
  EXPECT_GT(loop.snapshot()->truth.position_m.z(), 1.0);
  EXPECT_FALSE(loop.snapshot()->truth.collided);
}

TEST(FlightLoop, ATicksEventsAreHandedOnAfterTheStateTheyCameFrom) {
  // A client that hears "mission_finished" and asks for the state must not be
  // told the mission is still running: when the tick hook gets a tick's
  // events, the published snapshot is already that tick's.
  FlightLoop loop(emptyCorridor(), {}, {}, 20.0);
  std::mutex m;
  int ticks = 0, stale = 0;
  bool finished_seen = false, running_after_finish = false;
  loop.onTick([&](FlightLoop::Flight& f, std::vector<skills::MissionEvent>&& events) {
    const auto snap = loop.snapshot();
    std::lock_guard lk(m);
    ++ticks;
    if (snap->t_s != f.vehicle.time()) ++stale;
    for (const auto& e : events)
      if (e.type == "mission_finished") {
        finished_seen = true;
        running_after_finish = snap->running;
      }
  });
  loop.start();
  ASSERT_TRUE(loop.call([](FlightLoop::Flight& f) {
    const auto r = skills::validateScript(
        nlohmann::json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"}]})"), f.exec.world(),
        f.exec.snapshot());
    return r.ok() && f.exec.start("m-1", r.steps);
  }));
  ASSERT_TRUE(eventually([&] {
    std::lock_guard lk(m);
    return finished_seen;
  }));
  loop.stop();
  std::lock_guard lk(m);
  EXPECT_GT(ticks, 10);
  EXPECT_EQ(stale, 0) << "of " << ticks << " ticks";
  EXPECT_FALSE(running_after_finish);
}

TEST(FlightLoop, TelemetryCarriesTheWayOutWhileFlying) {
  // The page draws the committed way out: while the vehicle flies down the
  // corridor the telemetry has it, starting where the vehicle is and ending at
  // rest; on the ground it is empty.
  FlightLoop loop(emptyCorridor(), {}, {}, 20.0);
  loop.start();
  EXPECT_TRUE(loop.snapshot()->telemetry["way_out"].empty());
  const bool started = loop.call([](FlightLoop::Flight& f) {
    const auto r = skills::validateScript(
        nlohmann::json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"},
                                 {"skill": "goto", "landmark": "end_of_corridor"}]})"),
        f.exec.world(), f.exec.snapshot());
    return r.ok() && f.exec.start("m-1", r.steps);
  });
  ASSERT_TRUE(started);
  nlohmann::json seen;
  ASSERT_TRUE(eventually([&] {
    const auto snap = loop.snapshot();
    const auto& t = snap->telemetry;
    if (t["velocity_mps"]["x"].get<double>() < 0.5 || t["way_out"].size() < 3) return false;
    seen = t;
    return true;
  }));
  const auto& w = seen["way_out"];
  const Eigen::Vector3d first(w[0][0], w[0][1], w[0][2]);
  const Eigen::Vector3d here(seen["position_m"]["x"], seen["position_m"]["y"],
                             seen["position_m"]["z"]);
  EXPECT_LT((first - here).norm(), 0.3);
  // It goes forward (the direction of flight) and stops: its last two points
  // are closer together than its first two.
  const auto at = [&](std::size_t i) { return Eigen::Vector3d(w[i][0], w[i][1], w[i][2]); };
  EXPECT_GT(at(w.size() - 1).x(), first.x());
  EXPECT_LT((at(w.size() - 1) - at(w.size() - 2)).norm(), (at(1) - at(0)).norm());
  EXPECT_TRUE(seen["route"].is_array());
  loop.stop();
}

}  // namespace
}  // namespace sf::server
