// The REST API and the event stream with the builtin provider: missions over
// HTTP, bad input of every kind, authentication, the cap on event streams,
// resume by Last-Event-ID, and the OpenAPI file against the routes served.

#include "server_fixture.hpp"
#include "skills/ground_guard.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace sf::server::testing {
namespace {

std::unique_ptr<Provider> builtin() {
  return makeBuiltinProvider();
}

const json kTakeoff = {{"version", 1}, {"steps", {{{"skill", "takeoff"}, {"altitude_m", 1.0}}}}};
const json kHover = {{"version", 1},
                     {"steps", {{{"skill", "takeoff"}}, {{"skill", "hover"}, {"duration_s", 60}}}}};

TEST(HttpApi, BuiltinChatTakesOffAndLandsInTheWorld) {
  TestServer s(testConfig(), builtin());
  EventStream events(s.port());
  ASSERT_TRUE(events.waitConnected());
  const auto [status, body] = s.post("/api/v1/chat", {{"text", "take off to one metre and land"}});
  ASSERT_EQ(status, 200) << body.dump();
  EXPECT_EQ(body["script"]["steps"][0]["skill"], "takeoff");
  const std::string id = body["mission"]["id"];
  const auto done = events.waitEvent("mission_finished", 150.0, id);
  ASSERT_TRUE(done);
  EXPECT_EQ((*done)["data"]["status"], "succeeded");
  EXPECT_TRUE(s.agent().truth().landed);
  EXPECT_LT(s.agent().truth().position_m.z(), 0.1);
  // The first thing streamed back is the reply, then the mission's events. The
  // autopilot's own narration (a walker seen from the ground) may come at any
  // time, so only the chat's and the mission's events are ordered here.
  const std::set<std::string> autopilot = {"person_detected", "collision_predicted",
                                           "no_safe_trajectory", "evading"};
  std::vector<json> ours;
  for (const auto& e : events.events())
    if (!autopilot.count(e["type"].get<std::string>())) ours.push_back(e);
  ASSERT_GE(ours.size(), 3u);
  EXPECT_EQ(ours[0]["type"], "user_message");
  EXPECT_EQ(ours[1]["type"], "reply");
  EXPECT_EQ(ours[1]["message"], body["reply"]);
  EXPECT_EQ(ours[2]["type"], "mission_created");
}

TEST(HttpApi, BuiltinRefusalsAreRepliesWithoutMotion) {
  TestServer s(testConfig(), builtin());
  const auto [status, body] = s.post("/api/v1/chat", {{"text", "fly to the moon"}});
  EXPECT_EQ(status, 200);
  EXPECT_FALSE(body.contains("mission"));
  EXPECT_FALSE(body["reply"].get<std::string>().empty());
  EXPECT_TRUE(s.agent().truth().landed);
}

TEST(HttpApi, MissionsAreValidatedStartedListedAndOneRunsAtATime) {
  TestServer s(testConfig(), builtin());
  // Every problem, with its path, and nothing starts.
  const json bad = {{"version", 1},
                    {"steps",
                     {{{"skill", "takeoff"}, {"altitude_m", 12}},
                      {{"skill", "goto"}, {"landmark", "kitchen"}},
                      {{"skill", "teleport"}}}}};
  const auto [s422, invalid] = s.post("/api/v1/missions", {{"script", bad}});
  EXPECT_EQ(s422, 422);
  EXPECT_EQ(invalid["error"]["code"], "validation_failed");
  std::set<std::string> paths;
  for (const auto& d : invalid["error"]["details"]) paths.insert(d["path"]);
  EXPECT_TRUE(paths.count("/steps/0/altitude_m")) << invalid.dump();
  EXPECT_TRUE(paths.count("/steps/1/landmark")) << invalid.dump();
  EXPECT_TRUE(paths.count("/steps/2/skill")) << invalid.dump();
  EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);

  const auto [s201, started] = s.post("/api/v1/missions", {{"script", kHover}});
  ASSERT_EQ(s201, 201) << started.dump();
  const std::string id = started["mission"]["id"];
  EXPECT_EQ(started["mission"]["status"], "running");
  // Busy: a second mission is refused, the chat too.
  const auto [s409, busy] = s.post("/api/v1/missions", {{"script", kTakeoff}});
  EXPECT_EQ(s409, 409);
  EXPECT_EQ(busy["error"]["code"], "busy");
  EXPECT_EQ(s.post("/api/v1/chat", {{"text", "turn left"}}).first, 409);
  // The state shows it.
  ASSERT_TRUE(waitFor([&] { return s.get("/api/v1/state").second["mission"]["id"] == id; }, 5));
  const auto [sm, one] = s.get("/api/v1/missions/" + id);
  EXPECT_EQ(sm, 200);
  EXPECT_EQ(one["status"], "running");
  EXPECT_TRUE(one["result"].is_null());
  // The emergency stop is always taken, and ends it.
  const auto [se, estop] = s.post("/api/v1/estop", json::object());
  EXPECT_EQ(se, 200);
  EXPECT_EQ(estop["mission"]["id"], id);
  const auto after = s.get("/api/v1/missions/" + id).second;
  EXPECT_EQ(after["status"], "stopped");
  EXPECT_EQ(after["result"]["reason"], "emergency stop");
  // Cancelling it now, or an unknown mission.
  EXPECT_EQ(s.post("/api/v1/missions/" + id + "/cancel", json::object()).second["error"]["code"],
            "not_running");
  EXPECT_EQ(s.post("/api/v1/missions/m-999/cancel", json::object()).first, 404);
  EXPECT_EQ(s.get("/api/v1/missions/m-999").first, 404);
  // A new one runs, and the history is newest first.
  const auto [s2, second] =
      s.post("/api/v1/missions", {{"script", {{"version", 1}, {"steps", {{{"skill", "land"}}}}}}});
  ASSERT_EQ(s2, 201) << second.dump();
  const auto list = s.get("/api/v1/missions").second["missions"];
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["id"], second["mission"]["id"]);
  EXPECT_EQ(list[1]["id"], id);
}

// `curl -X POST $SF/api/v1/estop` sends no Content-Length; it must still stop.
TEST(HttpApi, TheEmergencyStopNeedsNoBody) {
  TestServer s(testConfig(), builtin());
  ASSERT_EQ(s.post("/api/v1/missions", {{"script", kHover}}).first, 201);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(s.port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string request = "POST /api/v1/estop HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  ASSERT_EQ(::send(fd, request.data(), request.size(), 0), static_cast<ssize_t>(request.size()));
  std::string answer;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
    answer.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  EXPECT_EQ(answer.rfind("HTTP/1.1 200", 0), 0u) << answer;
  EXPECT_NE(answer.find("\"stopped\":true"), std::string::npos) << answer;
  EXPECT_FALSE(s.agent().truth().mission_running);
}

TEST(HttpApi, CancelBrakesAndHovers) {
  TestServer s(testConfig(), builtin());
  const auto [st, started] = s.post("/api/v1/missions", {{"script", kHover}});
  ASSERT_EQ(st, 201);
  const std::string id = started["mission"]["id"];
  ASSERT_TRUE(s.waitSim([&] { return s.agent().truth().position_m.z() > 0.8; }, 50.0));
  const auto [sc, cancelled] = s.post("/api/v1/missions/" + id + "/cancel", json::object());
  EXPECT_EQ(sc, 200);
  EXPECT_EQ(cancelled["mission"]["status"], "cancelled");
  const double z = s.agent().truth().position_m.z();
  s.waitSim([] { return false; }, 2.0);  // two simulated seconds later: still up there
  EXPECT_FALSE(s.agent().truth().landed);
  EXPECT_NEAR(s.agent().truth().position_m.z(), z, 0.3);
}

TEST(HttpApi, MalformedAndWrongRequestsGetClearErrorsAndChangeNothing) {
  TestServer s(testConfig(), builtin());
  auto c = s.client();
  struct Case {
    const char* path;
    std::string body;
    int status;
    const char* code;
  };
  const std::vector<Case> cases = {
      {"/api/v1/chat", "{\"text\": ", 400, "malformed_json"},
      {"/api/v1/chat", "", 400, "malformed_json"},
      // Found by fuzz_script: valid syntax, a number beyond double's range (it
      // escaped the decoder as nlohmann's out_of_range).
      {"/api/v1/chat", "{\"text\": 998999E9999}", 400, "malformed_json"},
      {"/api/v1/missions", "{\"script\": {\"version\": 1e999}}", 400, "malformed_json"},
      {"/api/v1/chat", "[1, 2]", 400, "invalid_request"},
      {"/api/v1/chat", "{\"text\": 5}", 400, "invalid_request"},
      {"/api/v1/chat", "{\"text\": \"   \"}", 400, "invalid_request"},
      {"/api/v1/chat", "{\"text\": \"take off\", \"sudo\": true}", 400, "invalid_request"},
      {"/api/v1/chat", "{\"text\": \"" + std::string(2001, 'a') + "\"}", 400, "invalid_request"},
      {"/api/v1/missions", "{\"script\": \"takeoff\"}", 400, "invalid_request"},
      {"/api/v1/missions", "{\"steps\": []}", 400, "invalid_request"},
      {"/api/v1/missions", "{\"script\": {\"version\": 2, \"steps\": []}}", 422,
       "validation_failed"},
      {"/api/v1/nothing", "{}", 404, "not_found"},
  };
  for (const auto& k : cases) {
    auto r = c.Post(k.path, k.body, "application/json");
    ASSERT_TRUE(r) << k.path;
    EXPECT_EQ(r->status, k.status) << k.body.substr(0, 80);
    const json j = json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << r->body;
    EXPECT_EQ(j["error"]["code"], k.code) << k.body.substr(0, 80) << " -> " << r->body;
    EXPECT_FALSE(j["error"]["message"].get<std::string>().empty());
  }
  auto r = c.Get("/api/v1/nope");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(json::parse(r->body)["error"]["message"], "no route GET /api/v1/nope");
  EXPECT_TRUE(s.agent().truth().landed);
  EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);
}

TEST(HttpApi, AnOversizedBodyGets413) {
  ServerConfig config = testConfig();
  config.limits.max_body_bytes = 4096;
  TestServer s(config, builtin());
  auto c = s.client();
  const std::string big = "{\"text\": \"" + std::string(10000, 'a') + "\"}";
  auto r = c.Post("/api/v1/chat", big, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(json::parse(r->body)["error"]["code"], "payload_too_large");
  // A script above the script limit, in a body under the body limit.
  config.limits.max_body_bytes = 1 << 20;
  config.limits.script.max_bytes = 1024;
  TestServer s2(config, builtin());
  json steps = json::array();
  for (int i = 0; i < 40; ++i) steps.push_back({{"skill", "report"}, {"text", "hello there"}});
  const auto [status, body] =
      s2.post("/api/v1/missions", {{"script", {{"version", 1}, {"steps", steps}}}});
  EXPECT_EQ(status, 413) << body.dump();
  // A body sent form-encoded (curl --data-binary without a type) is held to
  // 8 KiB below the server's limits: said so, rather than "too large".
  auto form = c.Post("/api/v1/voice", std::string(20000, 'R'), "application/x-www-form-urlencoded");
  ASSERT_TRUE(form);
  EXPECT_EQ(form->status, 413);
  const std::string said = json::parse(form->body)["error"]["message"];
  EXPECT_NE(said.find("audio/wav"), std::string::npos) << said;
  EXPECT_TRUE(s.agent().truth().landed);
  // The server still answers.
  EXPECT_EQ(s.get("/healthz").first, 200);
}

TEST(HttpApi, ATokenIsRequiredOnEveryRouteButHealthz) {
  ServerConfig config = testConfig();
  config.token = "a-long-enough-test-token";
  TestServer s(config, builtin());
  httplib::Client anon("127.0.0.1", s.port());
  EXPECT_EQ(anon.Get("/healthz")->status, 200);
  // The page's files are public (they hold no data); the API is not.
  EXPECT_EQ(anon.Get("/")->status, 200);
  for (const auto& route : HttpApi::routes()) {
    if (std::string(route.path).rfind("/api/", 0) != 0) continue;
    std::string path = route.path;
    if (const auto at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, "m-1");
    auto r = std::string(route.method) == "GET" ? anon.Get(path.c_str())
                                                : anon.Post(path.c_str(), "{}", "application/json");
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 401) << route.method << " " << path;
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "unauthenticated");
  }
  httplib::Client wrong("127.0.0.1", s.port());
  wrong.set_bearer_token_auth("a-long-enough-test-tokem");
  EXPECT_EQ(wrong.Get("/api/v1/state")->status, 401);
  EXPECT_EQ(wrong.Post("/api/v1/estop", "", "application/json")->status, 401);
  // Nothing happened to the vehicle through the refused requests.
  EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);
  EXPECT_EQ(s.get("/api/v1/state").first, 200);  // the right token
  // The event stream takes it as a query parameter (browsers cannot set headers).
  EventStream ok(s.port(), "?access_token=a-long-enough-test-token");
  ASSERT_TRUE(ok.waitConnected());
  EventStream refused(s.port(), "");
  ASSERT_TRUE(waitFor([&] { return refused.finished(); }, 5));
  EXPECT_EQ(refused.status(), 401);
}

TEST(HttpApi, EventStreamsBeyondTheCapAreRefusedAndTheServerStillAnswers) {
  ServerConfig config = testConfig();
  config.limits.max_sse_clients = 3;
  TestServer s(config, builtin());
  std::vector<std::unique_ptr<EventStream>> streams;
  for (int i = 0; i < 3; ++i) {
    streams.push_back(std::make_unique<EventStream>(s.port()));
    ASSERT_TRUE(streams.back()->waitConnected());
  }
  EXPECT_EQ(s.api().sseClients(), 3);
  auto c = s.client();
  auto r = c.Get("/api/v1/events");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503);
  EXPECT_EQ(json::parse(r->body)["error"]["code"], "too_many_clients");
  EXPECT_EQ(r->get_header_value("Retry-After"), "5");
  // Others are served meanwhile, and the streams carry what happens.
  EXPECT_EQ(s.get("/api/v1/state").first, 200);
  const auto [st, body] = s.post("/api/v1/chat", {{"text", "take off"}});
  EXPECT_EQ(st, 200);
  for (auto& e : streams) EXPECT_TRUE(e->waitEvent("mission_started", 25.0));
  // Clients that hang up free their slots (no stream thread is left behind).
  streams.clear();
  ASSERT_TRUE(waitFor([&] { return s.api().sseClients() == 0; }, 5));
  for (int i = 0; i < 3; ++i) {
    streams.push_back(std::make_unique<EventStream>(s.port()));
    ASSERT_TRUE(streams.back()->waitConnected());
  }
  EXPECT_EQ(s.api().sseClients(), 3);
}

std::size_t threadCount() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

TEST(HttpApi, AClientThatVanishesMidStreamIsLetGo) {
  TestServer s(testConfig(), builtin());
  // Warm the pool up, then count the process's threads.
  {
    EventStream warm(s.port());
    warm.waitConnected();
  }
  ASSERT_TRUE(waitFor([&] { return s.api().sseClients() == 0; }, 5));
  const std::size_t threads = threadCount();
  for (int round = 0; round < 10; ++round) {
    // A raw socket that reads the start of the stream and then just closes.
    httplib::Client c("127.0.0.1", s.port());
    int chunks = 0;
    c.Get("/api/v1/events", [&](const char*, std::size_t) { return ++chunks < 2; });
  }
  ASSERT_TRUE(waitFor([&] { return s.api().sseClients() == 0; }, 5));
  EXPECT_EQ(s.get("/healthz").first, 200);
  EXPECT_EQ(threadCount(), threads);
}

TEST(HttpApi, FinishedMissionsAreWrittenToTheDataDir) {
  ServerConfig config = testConfig();
  const auto dir =
      std::filesystem::temp_directory_path() / ("safeflight_data_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  config.data_dir = dir.string();
  TestServer s(config, builtin());
  const auto [st, body] = s.post("/api/v1/missions", {{"script", kTakeoff}});
  ASSERT_EQ(st, 201);
  const std::string id = body["mission"]["id"];
  const auto file = dir / "missions" / (id + ".json");
  ASSERT_TRUE(waitFor([&] { return std::filesystem::exists(file); }, 20));
  std::ifstream in(file);
  const json record = json::parse(in);
  EXPECT_EQ(record["id"], id);
  EXPECT_EQ(record["status"], "succeeded");
  EXPECT_EQ(record["script"], kTakeoff);
  EXPECT_EQ(record["events"].back()["type"], "mission_finished");
  std::filesystem::remove_all(dir);
}

TEST(HttpApi, LastEventIdResumesWhereTheClientLeftOff) {
  TestServer s(testConfig(), builtin());
  for (int i = 0; i < 3; ++i) s.post("/api/v1/chat", {{"text", "fly to the moon"}});
  const std::int64_t last = s.get("/api/v1/state").second["last_event_id"];
  ASSERT_GE(last, 6);
  EventStream resumed(s.port(), "", {{"Last-Event-ID", std::to_string(last - 3)}});
  ASSERT_TRUE(waitFor([&] { return resumed.events().size() >= 3; }, 5));
  const auto got = resumed.events();
  EXPECT_EQ(got[0]["id"], last - 2);
  EXPECT_EQ(got[2]["id"], last);
  // The frames carry the ids, for the browser's EventSource to resume by.
  for (const auto& f : resumed.frames())
    if (f.event.empty()) {
      EXPECT_EQ(f.id, std::to_string(last - 2));
      break;
    }
  // The query form, from the start of what the server keeps.
  EventStream all(s.port(), "?last_event_id=0");
  ASSERT_TRUE(waitFor([&] { return all.events().size() >= static_cast<std::size_t>(last); }, 5));
  EXPECT_EQ(all.events()[0]["id"], 1);
  // An id from the future is said to be lost, and the stream goes on.
  EventStream future(s.port(), "?last_event_id=999999");
  ASSERT_TRUE(waitFor([&] { return !future.frames().empty(); }, 5));
  EXPECT_EQ(future.frames()[0].event, "events_lost");
  auto c = s.client();
  EXPECT_EQ(c.Get("/api/v1/events?last_event_id=abc")->status, 400);
}

TEST(HttpApi, TelemetryStreamsThePose) {
  TestServer s(testConfig(), builtin());
  EventStream events(s.port(), "");
  ASSERT_TRUE(waitFor(
      [&] {
        for (const auto& f : events.frames())
          if (f.event == "telemetry") return true;
        return false;
      },
      5));
  for (const auto& f : events.frames()) {
    if (f.event != "telemetry") continue;
    EXPECT_TRUE(f.id.empty());  // not resumable: it is a snapshot
    const json t = json::parse(f.data);
    EXPECT_EQ(t["mode"], "landed");
    EXPECT_TRUE(t["position_m"].contains("x"));
    break;
  }
}

TEST(HttpApi, StateWorldAndSkillsDescribeWhatIsThere) {
  TestServer s(testConfig(), builtin());
  const auto state = s.get("/api/v1/state").second;
  EXPECT_EQ(state["mode"], "landed");
  EXPECT_EQ(state["scenario"], "corridor");
  EXPECT_EQ(state["battery"]["percent"], 100.0);  // full, on the ground
  EXPECT_TRUE(state["battery"]["simulated"].get<bool>());
  EXPECT_EQ(state["failsafes"], nlohmann::json::array());
  EXPECT_TRUE(state["maneuver"].is_null());
  const auto world = s.get("/api/v1/world").second;
  EXPECT_EQ(world["geofence"]["max"][0], 15.0);
  bool has_end = false;
  for (const auto& l : world["landmarks"]) has_end = has_end || l["name"] == "end_of_corridor";
  EXPECT_TRUE(has_end);
  EXPECT_GE(world["obstacles"].size(), 2u);
  EXPECT_GE(world["simulated_people"]["people"].size(), 1u);
  const auto skills = s.get("/api/v1/skills").second;
  ASSERT_EQ(skills["skills"].size(), 12u);
  EXPECT_EQ(skills["skills"][0]["name"], "takeoff");
  EXPECT_EQ(skills["script_schema"]["properties"]["version"]["const"], 1);
}

// The OpenAPI file is what is served, and it lists exactly the routes served.
TEST(HttpApi, OpenApiDescribesEveryRouteAndOnlyThose) {
  TestServer s(testConfig(), builtin());
  std::ifstream in(kSource + "/docs/openapi.json");
  std::stringstream text;
  text << in.rdbuf();
  const json file = json::parse(text.str());
  const auto [status, served] = s.get("/api/v1/openapi.json");
  ASSERT_EQ(status, 200);
  EXPECT_EQ(served, file);
  std::set<std::string> documented, routed;
  for (const auto& [path, ops] : file["paths"].items())
    for (const auto& [method, op] : ops.items())
      if (method != "parameters") {
        std::string m = method;
        for (auto& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        documented.insert(m + " " + path);
        EXPECT_TRUE(op.contains("responses")) << path;
      }
  for (const auto& r : HttpApi::routes()) routed.insert(std::string(r.method) + " " + r.path);
  EXPECT_EQ(documented, routed);
  // Every error code the server sends is in the Error schema.
  std::set<std::string> codes;
  for (const auto& c :
       file["components"]["schemas"]["Error"]["properties"]["error"]["properties"]["code"]["enum"])
    codes.insert(c);
  for (const char* c :
       {"malformed_json", "invalid_request", "unauthenticated", "not_found", "busy", "wrong_state",
        "not_running", "payload_too_large", "validation_failed", "llm_unavailable",
        "too_many_clients", "invalid_audio", "transcriber_unavailable", "internal"})
    EXPECT_TRUE(codes.count(c)) << c;
}

// A failsafe through the server: the battery runs low mid-mission; the
// stream says so, the mission fails with the reason, the vehicle flies home
// and lands, /state shows the battery and the raised failsafe, and a new
// take-off is refused with the reason while nothing moves.
TEST(HttpApi, ALowBatteryIsStreamedTheVehicleGoesHomeAndTakeOffIsRefused) {
  ServerConfig c = testConfig();
  c.safety.battery.initial_percent = 30.5;
  c.safety.battery.charge_percent_per_min = 0.0;
  TestServer s(c, builtin());
  EventStream events(s.port());
  ASSERT_TRUE(events.waitConnected());
  const auto [status, body] =
      s.post("/api/v1/chat", {{"text", "take off and fly to the end of the corridor"}});
  ASSERT_EQ(status, 200) << body.dump();
  ASSERT_TRUE(body.contains("mission")) << body.dump();
  const std::string id = body["mission"]["id"];
  const auto low = events.waitEvent("failsafe", 100.0, id);
  ASSERT_TRUE(low);
  EXPECT_EQ((*low)["data"]["failsafe"], "battery_low");
  EXPECT_NE((*low)["message"].get<std::string>().find("returning home"), std::string::npos);
  const auto done = events.waitEvent("mission_finished", 25.0, id);
  ASSERT_TRUE(done);
  EXPECT_EQ((*done)["data"]["status"], "failed");
  EXPECT_EQ(s.get("/api/v1/state").second["maneuver"], "return_home");
  ASSERT_TRUE(events.waitEvent("landed", 150.0));
  const auto state = s.get("/api/v1/state").second;
  EXPECT_LT(state["battery"]["percent"].get<double>(), 30.0);
  ASSERT_EQ(state["failsafes"].size(), 1u) << state["failsafes"].dump();
  EXPECT_EQ(state["failsafes"][0]["failsafe"], "battery_low");
  const auto truth = s.agent().truth();
  EXPECT_TRUE(truth.landed);
  // Home by the vehicle's own estimate (what it flies), or a landing moved out
  // of the walker's way when it says so (the server's world runs in real time,
  // so where the walker is then depends on the machine); the truth is off by
  // the odometry's drift, which grows with the flight and with frames the
  // camera drops (more of them under the sanitizers): docs/simulator.md.
  const double estimate = std::hypot(state["position_m"]["x"].get<double>() - 0.5,
                                     state["position_m"]["y"].get<double>());
  const double off = std::hypot(truth.position_m.x() - 0.5, truth.position_m.y());
  bool moved = false;
  for (const auto& e : events.events()) moved = moved || e.value("type", "") == "landing_moved";
  const double allowed = moved ? skills::GroundParams{}.land_search_radius_m + 0.4 : 0.4;
  EXPECT_LT(estimate, allowed);
  EXPECT_LT(off, allowed + 0.4) << "estimate " << estimate;
  const auto [st2, refused] = s.post(
      "/api/v1/missions",
      nlohmann::json::parse(R"({"script": {"version": 1, "steps": [{"skill": "takeoff"}]}})"));
  EXPECT_EQ(st2, 409) << refused.dump();
  EXPECT_EQ(refused["error"]["code"], "wrong_state");
  EXPECT_NE(refused["error"]["message"].get<std::string>().find("battery"), std::string::npos);
  EXPECT_TRUE(s.agent().truth().landed);
}

}  // namespace
}  // namespace sf::server::testing
