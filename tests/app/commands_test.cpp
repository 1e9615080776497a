// The subcommands run in-process, as a user would run them.

#include "app/commands/commands.hpp"
#include "app/png_io.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

namespace sf::app {
namespace {

namespace fs = std::filesystem;
const std::string kSource = SAFEFLIGHT_SOURCE_DIR;

fs::path freshDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("safeflight_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

TEST(RenderCommand, WritesImagesThatDecodeToTheScene) {
  const fs::path dir = freshDir("render");
  ASSERT_EQ(render({"--scenario", kSource + "/scenarios/corridor.json", "--t", "7", "--out",
                    dir.string()}),
            0);
  for (const char* f :
       {"depth.png", "rgb.png", "mask.png", "depth_color.png", "mask_color.png", "frame.json"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;

  const auto depth = io::readPng16((dir / "depth.png").string());
  const auto mask = io::readPng16((dir / "mask.png").string());
  ASSERT_EQ(depth.width, 640);
  ASSERT_EQ(depth.height, 480);
  nlohmann::json meta;
  std::ifstream(dir / "frame.json") >> meta;
  // At t = 7 the walker is at x = 5, 4.5 m ahead: the centre pixel is the person.
  int person_id = -1;
  for (const auto& o : meta["objects"])
    if (o["class"] == "person") person_id = o["id"];
  ASSERT_GT(person_id, 0);
  EXPECT_EQ(mask.at(320, 240), person_id);
  // The person's near face, 4.5 m minus half the body's depth (0.22-0.34 m drawn)
  // ahead: the mean of the 5x5 valid pixels around the centre (noise sigma 0.08 m each).
  double sum = 0;
  int valid = 0;
  for (int dv = -2; dv <= 2; ++dv)
    for (int du = -2; du <= 2; ++du)
      if (const auto mm = depth.at(320 + du, 240 + dv); mm > 0) {
        sum += mm / 1000.0;
        ++valid;
      }
  ASSERT_GE(valid, 20);                               // 1 % of pixels are invalid
  EXPECT_NEAR(sum / valid, 4.5 - 0.14, 0.03 + 0.07);  // half the depth range + 4 sigma of the mean
  EXPECT_NEAR(meta["intrinsics"]["fx"].get<double>(), 320.0 / std::tan(43.5 * M_PI / 180), 1e-9);
  EXPECT_GT(meta["valid_depth_fraction"].get<double>(), 0.5);
  fs::remove_all(dir);
}

TEST(RenderCommand, SameSeedSameFiles) {
  const fs::path a = freshDir("render_a"), b = freshDir("render_b");
  const std::string scen = kSource + "/scenarios/scene2.json";
  ASSERT_EQ(render({"--scenario", scen, "--t", "3.3", "--seed", "9", "--out", a.string()}), 0);
  ASSERT_EQ(render({"--scenario", scen, "--t", "3.3", "--seed", "9", "--out", b.string()}), 0);
  EXPECT_EQ(io::readPng16((a / "depth.png").string()).data,
            io::readPng16((b / "depth.png").string()).data);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(RunCommand, RecordsAMissionFrameByFrameForTheReplay) {
  const fs::path dir = freshDir("run_record");
  fs::create_directories(dir);
  const std::string log = (dir / "mission.jsonl").string();
  ASSERT_EQ(run({"--scenario", kSource + "/scenarios/corridor.json", "--say",
                 "take off, go forward 1 meter and land", "--record", log}),
            0);
  std::ifstream in(log);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto header = nlohmann::json::parse(line);
  EXPECT_EQ(header["format"], "safeflight-flight-log/1");
  EXPECT_EQ(header["scenario"], "corridor");
  EXPECT_TRUE(header["goal"].is_null());  // a mission has no one goal
  EXPECT_FALSE(header["static"].empty());
  double last_t = -1.0, top = 0.0;
  std::set<std::string> activities;
  int frames = 0, said = 0;
  while (std::getline(in, line)) {
    const auto f = nlohmann::json::parse(line);
    EXPECT_GT(f["t"].get<double>(), last_t);
    last_t = f["t"].get<double>();
    top = std::max(top, f["uav"]["p"][2].get<double>());
    activities.insert(f["activity"].get<std::string>());
    if (f.contains("mission")) said += static_cast<int>(f["mission"].size());
    ++frames;
  }
  // Up to about the take-off's 1.2 m and back down, every phase logged, and
  // the mission's words with the frame they were said in.
  EXPECT_GT(frames, 100);
  EXPECT_GT(top, 1.0);
  EXPECT_TRUE(activities.count("takeoff") && activities.count("landing")) << activities.size();
  EXPECT_GE(said, 4);
  fs::remove_all(dir);
}

TEST(PngIo, SixteenBitRoundTrip) {
  sensor::Image<std::uint16_t> img(37, 11);
  for (std::size_t i = 0; i < img.data.size(); ++i)
    img.data[i] = static_cast<std::uint16_t>(i * 1777);
  const fs::path f =
      fs::temp_directory_path() / ("safeflight_png_" + std::to_string(::getpid()) + ".png");
  io::writePng(f.string(), img);
  EXPECT_EQ(io::readPng16(f.string()).data, img.data);
  fs::remove(f);
  EXPECT_THROW(io::readPng16("/nonexistent.png"), std::runtime_error);
}

// A port nobody listens on now: bind port 0, read what the kernel chose, close.
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0)
    throw std::runtime_error("no free port");
  ::close(fd);
  return ntohs(addr.sin_port);
}

// The test waits for the server to answer or to end, not for a guess at how
// long starting takes (4 s was not enough beside a sanitizer build's suite:
// the assertion left the server thread running and the test aborted). A
// port taken by another process between freePort() and the bind (two suites
// at once) is tried again with another.
TEST(ServeCommand, AnswersHealthzAndStops) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    const int port = freePort();
    std::atomic<bool> ended{false};
    int rc = -1;
    std::thread server([&] {
      rc = serve(
          {"--port", std::to_string(port), "--scenario", kSource + "/scenarios/corridor.json"});
      ended = true;
    });
    httplib::Client client("127.0.0.1", port);
    auto res = client.Get("/healthz");
    // A hang guard only: a slow start is waited for.
    const auto hung = std::chrono::steady_clock::now() + std::chrono::minutes(5);
    while (!res && !ended && std::chrono::steady_clock::now() < hung) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      res = client.Get("/healthz");
    }
    if (!res) {
      stopServing();
      server.join();
      if (rc != 0) continue;  // could not listen there: another port
      FAIL() << "the server neither answered nor failed";
    }
    EXPECT_EQ(res->status, 200);
    EXPECT_EQ(nlohmann::json::parse(res->body)["status"], "ok");
    const auto missing = client.Get("/nope");
    EXPECT_TRUE(missing);
    if (missing) {
      EXPECT_EQ(missing->status, 404);
      EXPECT_EQ(nlohmann::json::parse(missing->body)["error"]["code"], "not_found");
    }
    stopServing();
    server.join();
    EXPECT_EQ(rc, 0);
    return;
  }
  FAIL() << "the server could not listen on any of three free ports";
}

}  // namespace
}  // namespace sf::app
