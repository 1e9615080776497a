// Nothing lost across restarts: missions, their events and the stream's ids
// live in the SQLite store; a server restarted on the same data_dir lists the
// missions, records the one it died during as interrupted, resumes the event
// stream by Last-Event-ID, and finds the vehicle where it was (hovering or
// landed, as server_loss_action says). First with the server in-process, then
// with the real `safeflight serve` killed with SIGKILL mid-mission.

#include "server/agent/store.hpp"
#include "server_fixture.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <csignal>
#include <filesystem>

namespace sf::server::testing {
namespace {

std::unique_ptr<Provider> builtin() {
  return makeBuiltinProvider();
}

std::string freshDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("safeflight-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

ServerConfig storedConfig(const std::string& dir) {
  ServerConfig c = testConfig();
  c.data_dir = dir;
  return c;
}

const json kShort = json::parse(R"({"version": 1, "steps": [{"skill": "takeoff", "altitude_m": 1.0},
    {"skill": "land"}]})");
const json kLong = json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"},
    {"skill": "goto", "landmark": "end_of_corridor"}, {"skill": "land"}]})");

TEST(Store, KeepsEventsMissionsAndTheVehicle) {
  MissionStore s(":memory:");
  EXPECT_EQ(s.lastEventId(), 0);
  s.appendEvent(1, "", "user_message", R"({"id":1})");
  s.appendEvent(2, "m-1", "mission_created", R"({"id":2,"mission_id":"m-1"})");
  s.appendEvent(3, "m-1", "mission_finished", R"({"id":3,"mission_id":"m-1"})");
  EXPECT_THROW(s.appendEvent(3, "", "dup", "{}"), StoreError);  // ids are unique
  s.saveMission("m-1", 1, "running", {{"id", "m-1"}, {"status", "running"}});
  s.saveMission("m-2", 2, "succeeded", {{"id", "m-2"}, {"status", "succeeded"}});
  s.saveMission("m-1", 1, "failed", {{"id", "m-1"}, {"status", "failed"}});
  EXPECT_EQ(s.lastEventId(), 3);
  EXPECT_EQ(s.lastMissionSeq(), 2);
  ASSERT_EQ(s.missions(10).size(), 2u);
  EXPECT_EQ(s.missions(10)[0]["status"], "failed");  // replaced, oldest first
  EXPECT_EQ(s.missions(1).size(), 1u);
  EXPECT_EQ(s.missions(1)[0]["id"], "m-2");  // the newest
  EXPECT_TRUE(s.runningMissions().empty());
  EXPECT_EQ(s.missionEvents("m-1", 100).size(), 2u);
  const auto tail = s.lastEvents(2);
  ASSERT_EQ(tail.size(), 2u);
  EXPECT_EQ(tail[0].id, 2);
  EXPECT_EQ(tail[1].type, "mission_finished");
  EXPECT_FALSE(s.vehicle());
  s.saveVehicle({{"landed", false}});
  s.saveVehicle({{"landed", true}});
  EXPECT_EQ((*s.vehicle())["landed"], true);
  s.pruneEvents(1);
  EXPECT_EQ(s.eventCount(), 1);
  EXPECT_EQ(s.lastEventId(), 3);
  EXPECT_THROW(MissionStore("/nonexistent-dir/x/safeflight.db"), StoreError);
}

TEST(Restart, MissionsEventsAndTheStreamSurviveAndTheRunningOneIsInterrupted) {
  const std::string dir = freshDir("restart");
  std::int64_t before_stop = 0, resume_from = 0;
  Eigen::Vector3d last_seen;
  std::string done_id, cut_id;
  {
    TestServer s(storedConfig(dir), builtin());
    EventStream events(s.port());
    ASSERT_TRUE(events.waitConnected());
    auto [st, body] = s.post("/api/v1/missions", {{"script", kShort}});
    ASSERT_EQ(st, 201) << body.dump();
    done_id = body["mission"]["id"];
    ASSERT_TRUE(events.waitEvent("mission_finished", 150.0, done_id));
    std::tie(st, body) = s.post("/api/v1/missions", {{"script", kLong}});
    ASSERT_EQ(st, 201) << body.dump();
    cut_id = body["mission"]["id"];
    // Cut it off while it flies down the corridor.
    const auto step = events.waitEvent("step_started", 100.0, cut_id);
    ASSERT_TRUE(s.waitSim([&] { return s.agent().truth().position_m.x() > 3.0; }, 150.0));
    ASSERT_TRUE(step);
    resume_from = (*step)["id"];
    s.agent().stop();  // the world stops with the mission running
    before_stop = s.agent().hub().lastId();
    // What the vehicle last said of itself (its odometry's estimate), which the
    // store keeps; the truth differs from it by the odometry's drift and noise.
    const auto pos = s.agent().state()["position_m"];
    last_seen = {pos["x"].get<double>(), pos["y"].get<double>(), pos["z"].get<double>()};
  }
  TestServer s(storedConfig(dir), builtin());
  const Agent::Recovery rec = s.agent().recovery();
  EXPECT_EQ(rec.missions, 2u);
  EXPECT_EQ(rec.interrupted, 1u);
  EXPECT_GE(rec.last_event_id, before_stop);
  EXPECT_TRUE(rec.vehicle);

  const auto list = s.get("/api/v1/missions").second["missions"];
  ASSERT_EQ(list.size(), 2u) << list.dump();
  EXPECT_EQ(list[0]["id"], cut_id);
  EXPECT_EQ(list[0]["status"], "interrupted");
  EXPECT_EQ(list[1]["id"], done_id);
  EXPECT_EQ(list[1]["status"], "succeeded");
  const auto cut = s.get("/api/v1/missions/" + cut_id).second;
  EXPECT_EQ(cut["status"], "interrupted");
  EXPECT_EQ(cut["script"], kLong);
  ASSERT_FALSE(cut["events"].empty());
  EXPECT_EQ(cut["events"].front()["type"], "mission_created");
  EXPECT_EQ(cut["events"].back()["type"], "mission_interrupted");
  const auto done = s.get("/api/v1/missions/" + done_id).second;
  EXPECT_EQ(done["events"].back()["type"], "mission_finished");

  // The stream resumes by id across the restart: what came after the step
  // started, from before the stop, then the interruption, in order.
  EventStream resumed(s.port(), "?last_event_id=" + std::to_string(resume_from));
  ASSERT_TRUE(resumed.waitEvent("mission_interrupted", 25.0, cut_id));
  const auto got = resumed.events();
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.front()["id"], resume_from + 1);
  for (std::size_t i = 1; i < got.size(); ++i)
    EXPECT_EQ(got[i]["id"].get<std::int64_t>(), got[i - 1]["id"].get<std::int64_t>() + 1);
  EXPECT_GT(s.agent().hub().lastId(), before_stop);  // ids go on, never reused

  // Put back hovering where it was last seen (server_loss_action hold; it may
  // since have moved out of a walker's way), and it flies again.
  EXPECT_LT((rec.position_m - last_seen).norm(), 0.1);
  EXPECT_FALSE(rec.landed);
  const auto state = s.get("/api/v1/state").second;
  EXPECT_EQ(state["mode"], "hovering");
  EXPECT_GT(s.agent().truth().position_m.z(), 0.8);
  const auto [st, body] =
      s.post("/api/v1/missions",
             {{"script", json::parse(R"({"version": 1, "steps": [{"skill": "land"}]})")}});
  EXPECT_EQ(st, 201) << body.dump();
  EXPECT_EQ(body["mission"]["id"], "m-3");  // numbering goes on too
  std::filesystem::remove_all(dir);
}

TEST(Restart, WithServerLossActionLandTheVehicleIsFoundLanded) {
  const std::string dir = freshDir("restart-land");
  ServerConfig c = storedConfig(dir);
  c.server_loss_action = "land";
  double x = 0;
  {
    TestServer s(c, builtin());
    ASSERT_EQ(s.post("/api/v1/missions", {{"script", kLong}}).first, 201);
    ASSERT_TRUE(s.waitSim([&] { return s.agent().truth().position_m.x() > 3.0; }, 150.0));
    x = s.agent().truth().position_m.x();
  }
  TestServer s(c, builtin());
  EXPECT_TRUE(s.agent().truth().landed);
  EXPECT_LT(s.agent().truth().position_m.z(), 0.05);
  EXPECT_NEAR(s.agent().truth().position_m.x(), x, 0.8);
  EXPECT_EQ(s.get("/api/v1/state").second["mode"], "landed");
  std::filesystem::remove_all(dir);
}

// ----------------------------------------------------- the real binary, SIGKILLed

/// `safeflight serve` as a child process; its log read on a thread.
class ServerProcess {
 public:
  explicit ServerProcess(const std::vector<std::string>& args) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], 2);
      ::setenv("SAFEFLIGHT_TRANSCRIBER", "none", 1);  // no speech models to load
      ::close(fds[0]);
      ::close(fds[1]);
      std::vector<char*> argv;
      std::string bin = SAFEFLIGHT_BINARY;
      argv.push_back(bin.data());
      std::vector<std::string> copy = args;
      for (auto& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(bin.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] {
      char buf[4096];
      for (;;) {
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        if (n <= 0) break;
        std::lock_guard lock(m_);
        log_.append(buf, static_cast<std::size_t>(n));
      }
    });
  }
  ~ServerProcess() {
    kill(SIGKILL);
    if (reader_.joinable()) reader_.join();
    ::close(fd_);
  }
  /// The port from the "serving ... on http://127.0.0.1:PORT" line.
  int waitPort(double seconds) {
    int port = -1;
    waitFor(
        [&] {
          const std::string l = log();
          const auto at = l.find("on http://127.0.0.1:");
          if (at == std::string::npos) return false;
          port = std::atoi(l.c_str() + at + 20);
          return port > 0;
        },
        seconds);
    return port;
  }
  void kill(int sig) {
    if (pid_ <= 0) return;
    ::kill(pid_, sig);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  std::string log() const {
    std::lock_guard lock(m_);
    return log_;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::thread reader_;
  mutable std::mutex m_;
  std::string log_;
};

std::pair<int, json> call(int port, const std::string& method, const std::string& path,
                          const json& body = nullptr) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(10, 0);
  auto r =
      method == "GET" ? c.Get(path.c_str()) : c.Post(path.c_str(), body.dump(), "application/json");
  if (!r) return {0, nullptr};
  return {r->status, json::parse(r->body, nullptr, false)};
}

TEST(Restart, AServerKilledMidMissionRecordsItAsInterruptedOnRestart) {
  const std::string dir = freshDir("kill");
  const std::vector<std::string> args = {
      "serve",      "--port",     "0",
      "--data-dir", dir,          "--sim-speed",
      "4",          "--scenario", kSource + "/scenarios/corridor.json"};
  std::string id;
  double x_at_kill = 0;
  {
    ServerProcess p(args);
    const int port = p.waitPort(60.0);
    ASSERT_GT(port, 0) << p.log();
    const auto [st, body] = call(port, "POST", "/api/v1/missions", {{"script", kLong}});
    ASSERT_EQ(st, 201) << body.dump();
    id = body["mission"]["id"];
    ASSERT_TRUE(waitFor(
        [&] {
          x_at_kill = call(port, "GET", "/api/v1/state").second["position_m"]["x"].get<double>();
          return x_at_kill > 4.0;
        },
        30.0));
    p.kill(SIGKILL);  // no chance to write anything more
  }
  // What the killed server last wrote of the vehicle (its own estimate).
  Eigen::Vector3d saved;
  {
    const MissionStore store(dir + "/safeflight.db");
    const auto v = store.vehicle();
    ASSERT_TRUE(v.has_value());
    saved = {(*v)["position_m"][0].get<double>(), (*v)["position_m"][1].get<double>(),
             (*v)["position_m"][2].get<double>()};
  }
  // Saved every 0.5 s of simulated time, and the kill came after the poll: at
  // 1.5 m/s at most 0.75 m behind the polled x (plus 0.05 m of estimate noise).
  EXPECT_GE(saved.x(), x_at_kill - 0.75 - 0.05);
  ServerProcess p(args);
  const int port = p.waitPort(60.0);
  ASSERT_GT(port, 0) << p.log();
  EXPECT_NE(p.log().find("recorded as interrupted"), std::string::npos) << p.log();
  const auto list = call(port, "GET", "/api/v1/missions").second["missions"];
  ASSERT_EQ(list.size(), 1u) << list.dump();
  EXPECT_EQ(list[0]["id"], id);
  EXPECT_EQ(list[0]["status"], "interrupted");
  const auto mission = call(port, "GET", "/api/v1/missions/" + id).second;
  EXPECT_EQ(mission["script"], kLong);
  EXPECT_GE(mission["events"].size(), 3u);  // created, started, step events, interrupted
  const auto state = call(port, "GET", "/api/v1/state").second;
  EXPECT_EQ(state["mode"], "hovering");
  // Put back where it was saved (the new estimate's first reading: 0.05 m of noise).
  const Eigen::Vector3d back(state["position_m"]["x"].get<double>(),
                             state["position_m"]["y"].get<double>(),
                             state["position_m"]["z"].get<double>());
  EXPECT_LT((back - saved).norm(), 0.05) << back.transpose() << " vs " << saved.transpose();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sf::server::testing
