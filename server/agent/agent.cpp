#include "server/agent/agent.hpp"

#include "server/agent/atomic_file.hpp"
#include "server/agent/drawing.hpp"
#include "server/agent/log.hpp"
#include "skills/feedback.hpp"
#include "skills/interpreter.hpp"

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

namespace sf::server {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxEventsPerMission = 20000;
constexpr std::size_t kHubCapacity = 10000;   // the stream's buffer (EventHub's default)
constexpr std::size_t kEventsKept = 1000000;  // in the store

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

json xyz(const Eigen::Vector3d& p) {
  return {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}};
}
json xy(const Eigen::Vector2d& p) {
  return {{"x", p.x()}, {"y", p.y()}};
}
json box(const geometry::Aabb& b) {
  return {{"min", {b.min.x(), b.min.y(), b.min.z()}}, {"max", {b.max.x(), b.max.y(), b.max.z()}}};
}
double deg(double rad) {
  return rad * 180.0 / M_PI;
}

json problemsJson(const std::vector<skills::Problem>& problems) {
  json d = json::array();
  for (const auto& p : problems) d.push_back({{"path", p.path}, {"message", p.message}});
  return d;
}

}  // namespace

ApiReply errorReply(int status, const std::string& code, const std::string& message, json details) {
  ApiReply r;
  r.status = status;
  r.body = {{"error", {{"code", code}, {"message", message}, {"details", std::move(details)}}}};
  return r;
}

json MissionRecord::toJson(bool with_events) const {
  json j = {{"id", id},
            {"status", skills::to_string(report.status)},
            {"source", source},
            {"created_at", created_at},
            {"script", script},
            {"steps_total", report.steps_total},
            {"steps_done", report.steps_done},
            {"result", report.toJson()}};
  if (!request.empty()) j["request"] = request;
  if (with_events) {
    j["events"] = events;
    if (events_dropped) j["events_dropped"] = events_dropped;
  }
  return j;
}

MissionRecord MissionRecord::fromJson(const json& j) {
  MissionRecord r;
  r.id = j.value("id", "");
  r.source = j.value("source", "");
  r.request = j.value("request", "");
  r.created_at = j.value("created_at", "");
  r.script = j.value("script", json());
  r.report = skills::MissionReport::fromJson(j.value("result", json::object()));
  r.report.id = r.id;
  r.report.status = skills::missionStatusFrom(j.value("status", "idle"));
  return r;
}

namespace {
std::int64_t missionSeq(const std::string& id) {
  return id.rfind("m-", 0) == 0 ? std::atoll(id.c_str() + 2) : 0;
}
Eigen::Vector3d vec3(const json& j, const Eigen::Vector3d& fallback) {
  if (!j.is_array() || j.size() != 3) return fallback;
  for (const auto& v : j)
    if (!v.is_number()) return fallback;
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}
}  // namespace

Agent::Agent(const ServerConfig& config, const sim::Scenario& scenario,
             std::unique_ptr<Provider> provider)
    : config_(config), scenario_(scenario), provider_(std::move(provider)) {
  // The store first: a restarted server finds the vehicle where it was.
  std::optional<json> vehicle;
  if (!config_.data_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(config_.data_dir, ec);
    store_ = std::make_unique<MissionStore>(
        (std::filesystem::path(config_.data_dir) / "safeflight.db").string());
    vehicle = store_->vehicle();
    if (vehicle && vehicle->value("scenario", "") != scenario_.name) vehicle.reset();
  }
  vehicle::SimVehicleOptions fo;
  fo.seed = config_.seed;
  fo.start_landed = true;
  fo.battery = config_.safety.battery;
  if (vehicle) {
    // Where it was last seen; in the air only if it was flying and the flight
    // controller's server-loss action is to hold.
    const Eigen::Vector3d p = vec3((*vehicle)["position_m"], scenario_.start.position_m);
    fo.start_position_m = p;
    fo.start_yaw_rad = vehicle->value("yaw_rad", 0.0);
    fo.start_landed =
        vehicle->value("landed", true) || config_.server_loss_action == "land" || p.z() < 0.1;
  }
  flight_ = std::make_unique<vehicle::SimVehicle>(scenario_, fo);
  skills::ExecutorParams ep;
  ep.estop_action =
      config_.estop_action == "land" ? skills::EstopAction::kLand : skills::EstopAction::kHold;
  ep.safety = config_.safety;
  exec_ = std::make_unique<skills::MissionExecutor>(*flight_, ep);
  world_static_ = worldStatic();
  skills_ = {{"skills", skills::libraryJson(&exec_->world())},
             {"script_schema", skills::scriptSchema(&exec_->world(), config_.limits.script)}};
  if (vehicle) {
    exec_->setHome(vec3((*vehicle)["home_m"], exec_->snapshot().home_m));
    if ((*vehicle)["battery_percent"].is_number())
      flight_->setBatteryPercent((*vehicle)["battery_percent"].get<double>());
  }
  if (store_) {
    std::lock_guard lock(m_);
    recoverLocked(vehicle);
  }
  try {
    transcriber_ = makeTranscriber(config_.voice, exec_->world());
  } catch (const TranscriberError& e) {
    transcriber_error_ = e.what();
    log(std::string("voice is off: ") + e.what());
  }
}

Agent::~Agent() {
  stop();
}

void Agent::start() {
  if (thread_.joinable()) return;
  {
    std::lock_guard lk(run_m_);
    stopping_ = false;
  }
  thread_ = std::thread([this] { loop(); });
}

void Agent::stop() {
  {
    std::lock_guard lk(run_m_);
    stopping_ = true;
  }
  run_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (store_) {
    std::lock_guard lock(m_);
    saveVehicleLocked();  // where it is now, for the next start
  }
  hub_.close();
}

void Agent::loop() {
  // The flight loop ahead of the HTTP workers (which run at nice 10): nice −5
  // where allowed (CAP_SYS_NICE). Not real-time: a loop that falls behind (a
  // slow or instrumented build) never sleeps, and a SCHED_FIFO thread that
  // never sleeps starves every other thread on its core.
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), -5);
  errno = 0;
  const int nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
  {
    std::lock_guard s(samples_m_);
    samples_.nice = errno == 0 ? nice : 0;
  }
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(
      std::chrono::duration<double>(flight_->period() / config_.sim_speed));
  auto next = clock::now();
  std::unique_lock lk(run_m_);
  while (!stopping_) {
    lk.unlock();
    const auto t0 = clock::now();
    {
      std::lock_guard lock(m_);
      const auto t1 = clock::now();
      tickLocked();
      const auto t2 = clock::now();
      auto msOf = [](clock::duration d) {
        return std::chrono::duration<double, std::milli>(d).count();
      };
      std::lock_guard s(samples_m_);
      if (sampling_ && samples_.tick_ms.size() < 1000000) {
        samples_.lock_wait_ms.push_back(msOf(t1 - t0));
        samples_.tick_ms.push_back(msOf(t2 - t1));
        samples_.late_ms.push_back(std::max(0.0, msOf(t0 - next)));
      }
    }
    lk.lock();
    next += period;
    const auto now = clock::now();
    // Behind by more than half a second (a slow machine): do not race to catch
    // up; the world runs slower than the wall clock instead.
    if (now - next > std::chrono::milliseconds(500)) next = now;
    run_cv_.wait_until(lk, next, [&] { return stopping_; });
  }
}

void Agent::tickLocked() {
  publishLocked(exec_->tick());
  if (store_ && flight_->time() - vehicle_saved_t_ >= 0.5) saveVehicleLocked();
}

void Agent::saveVehicleLocked() {
  vehicle_saved_t_ = flight_->time();
  const auto v = exec_->snapshot();
  try {
    store_->saveVehicle({{"scenario", scenario_.name},
                         {"position_m", {v.position_m.x(), v.position_m.y(), v.position_m.z()}},
                         {"yaw_rad", v.yaw_rad},
                         {"landed", !v.flying},
                         {"home_m", {v.home_m.x(), v.home_m.y(), v.home_m.z()}},
                         {"battery_percent", flight_->battery().percent},
                         {"mission", running_id_},
                         {"t_s", flight_->time()},
                         {"saved_at", utcNow()}});
  } catch (const StoreError& e) {
    if (!store_failed_) log(std::string("store: ") + e.what() + "; flying on without it");
    store_failed_ = true;
  }
}

void Agent::persistEvent(const StreamedEvent& e, const json& event) {
  try {
    store_->appendEvent(e.id, event.value("mission_id", ""), e.type, e.data);
    if (e.id % 1000 == 0) store_->pruneEvents(kEventsKept);
  } catch (const StoreError& err) {
    if (!store_failed_) log(std::string("store: ") + err.what() + "; flying on without it");
    store_failed_ = true;
  }
}

void Agent::recoverLocked(const std::optional<json>& vehicle) {
  recovery_.store = true;
  recovery_.vehicle = vehicle.has_value();
  recovery_.position_m = flight_->world().uav().position_m;
  recovery_.landed = exec_->landed();
  // The stream's tail: ids go on from the last one stored.
  std::vector<StreamedEvent> tail;
  for (auto& e : store_->lastEvents(kHubCapacity))
    tail.push_back({e.id, std::move(e.type), std::move(e.data)});
  recovery_.events = tail.size();
  recovery_.last_event_id = store_->lastEventId();
  hub_.restore(std::move(tail), recovery_.last_event_id);
  hub_.setSink([this](const StreamedEvent& e, const json& event) { persistEvent(e, event); });

  for (const json& j : store_->missions(static_cast<std::size_t>(config_.limits.max_missions_kept)))
    records_.push_back(MissionRecord::fromJson(j));
  recovery_.missions = records_.size();
  next_mission_ = static_cast<int>(store_->lastMissionSeq()) + 1;

  // Missions the server died during: recorded as interrupted, and said.
  const auto v = exec_->snapshot();
  const std::string where =
      (v.flying ? "hovering at " : "landed at ") + skills::pointText(v.position_m);
  for (const json& j : store_->runningMissions()) {
    MissionRecord r = MissionRecord::fromJson(j);
    r.report.status = skills::MissionStatus::kInterrupted;
    r.report.reason = "the server stopped during the mission";
    r.report.summary =
        "Mission interrupted: the server stopped during it. After the restart the "
        "vehicle is " +
        where + ".";
    store_->saveMission(r.id, missionSeq(r.id), "interrupted", r.toJson(false));
    if (MissionRecord* mem = findLocked(r.id)) *mem = r;
    ++recovery_.interrupted;
    publishLocked(json{{"type", "mission_interrupted"},
                       {"t_s", flight_->time()},
                       {"mission_id", r.id},
                       {"message", r.report.summary},
                       {"data", {{"status", "interrupted"}, {"reason", r.report.reason}}}});
    log("mission " + r.id + " was running when the server stopped: recorded as interrupted");
  }
  log("store " + config_.data_dir + "/safeflight.db: " + std::to_string(recovery_.missions) +
      " missions, " + std::to_string(recovery_.interrupted) + " interrupted, events up to " +
      std::to_string(recovery_.last_event_id) + (vehicle ? ", vehicle " + where : std::string()));
  saveVehicleLocked();
}

void Agent::publishLocked(const std::vector<skills::MissionEvent>& events) {
  for (auto& e : events) {
    const bool finished = e.type == "mission_finished";
    json j = e.toJson();
    publishLocked(std::move(j));
    if (finished)
      if (MissionRecord* r = findLocked(e.mission_id)) finishRecordLocked(*r);
  }
}

void Agent::publishLocked(json event) {
  event["id"] = hub_.publish(event);
  const std::string mid = event.value("mission_id", "");
  if (mid.empty()) return;
  if (MissionRecord* r = findLocked(mid)) {
    if (r->events.size() < kMaxEventsPerMission)
      r->events.push_back(std::move(event));
    else
      ++r->events_dropped;
  }
}

MissionRecord* Agent::findLocked(const std::string& id) {
  for (auto it = records_.rbegin(); it != records_.rend(); ++it)
    if (it->id == id) return &*it;
  return nullptr;
}
const MissionRecord* Agent::findLocked(const std::string& id) const {
  for (auto it = records_.rbegin(); it != records_.rend(); ++it)
    if (it->id == id) return &*it;
  return nullptr;
}

void Agent::finishRecordLocked(MissionRecord& r) {
  r.report = exec_->report();
  if (running_id_ == r.id) running_id_.clear();
  if (store_) {
    try {
      store_->saveMission(r.id, missionSeq(r.id), skills::to_string(r.report.status),
                          r.toJson(false));
    } catch (const StoreError& e) {
      if (!store_failed_) log(std::string("store: ") + e.what() + "; flying on without it");
      store_failed_ = true;
    }
    saveVehicleLocked();
  }
  log("mission " + r.id + " " + skills::to_string(r.report.status) +
      (r.report.reason.empty() ? "" : ": " + r.report.reason));
  if (config_.data_dir.empty()) return;
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = fs::path(config_.data_dir) / "missions";
  fs::create_directories(dir, ec);
  try {
    writeFileAtomically(dir / (r.id + ".json"), r.toJson(true).dump(1) + "\n");
  } catch (const FileError& e) {
    log(e.what());
  }
}

ChatContext Agent::contextLocked() const {
  ChatContext c;
  c.world = &exec_->world();
  c.vehicle = exec_->snapshot();
  c.limits = config_.limits.script;
  c.vehicle_text = vehicleTextLocked();
  return c;
}

std::string Agent::vehicleTextLocked() const {
  const auto v = exec_->snapshot();
  char heading[32];
  std::snprintf(heading, sizeof heading, "%.0f", deg(v.yaw_rad));
  std::string s = std::string(v.flying ? "Flying (hovering) at " : "Landed at ") +
                  skills::pointText(v.position_m) + ", heading " + heading +
                  "° (0° is +x, 90° is +y). Take-off point " + skills::pointText(v.home_m) + ".";
  if (exec_->running()) s += " A mission is running.";
  return s;
}

json Agent::missionBriefLocked() const {
  if (running_id_.empty()) return nullptr;
  json j = {{"id", running_id_}, {"status", skills::to_string(exec_->status())}};
  const int step = exec_->currentStep();
  const auto& steps = exec_->steps();
  j["steps_total"] = steps.size();
  if (step >= 0 && step < static_cast<int>(steps.size())) {
    j["step"] = step;
    j["skill"] = steps[static_cast<std::size_t>(step)].skill;
  }
  return j;
}

json Agent::tracksLocked() const {
  json out = json::array();
  const double t = flight_->time();
  for (const auto& tr : flight_->tracks()) {
    if (tr.status != perception::TrackStatus::kConfirmed) continue;
    out.push_back({{"id", tr.id},
                   {"class", tr.class_id == perception::kClassPerson ? "person" : "unknown"},
                   {"position_m", xy(tr.positionAt(t))},
                   {"velocity_mps", xy(tr.kf.velocity())},
                   {"moving", tr.isMoving()},
                   {"width_m", tr.width_m},
                   {"height_m", tr.height_m}});
  }
  return out;
}

std::shared_ptr<const json> Agent::telemetryCachedLocked() const {
  if (!telemetry_ || telemetry_t_ != flight_->time()) {
    telemetry_ = std::make_shared<const json>(telemetryLocked());
    telemetry_t_ = flight_->time();
  }
  return telemetry_;
}

json Agent::telemetry() const {
  std::shared_ptr<const json> t;
  {
    std::lock_guard lock(m_);
    t = telemetryCachedLocked();
  }
  return *t;
}

json Agent::telemetryLocked() const {
  const auto s = flight_->state();
  const bool landed = exec_->landed();
  const vehicle::Vehicle& v = *flight_;
  const auto goal = v.mode() == autopilot::Mode::kIdle ? std::nullopt : v.goal();
  const sim::Clearance clearance = flight_->clearance();
  auto finite = [](double v) { return v < 1e8 ? json(v) : json(nullptr); };
  // A plan is drawn while it is being flown, not after (nor on the ground).
  const bool live_plan =
      !landed && !v.trajectory().empty() && v.trajectory().endTime() > flight_->time();
  return {{"type", "telemetry"},
          {"t_s", flight_->time()},
          {"mode", exec_->running() ? "mission"
                   : landed         ? "landed"
                                    : "hovering"},
          {"position_m", xyz(s.position_m)},
          {"velocity_mps", xyz(s.velocity_mps)},
          {"yaw_deg", deg(s.yaw_rad)},
          {"autopilot", autopilot::to_string(v.mode())},
          {"mission", missionBriefLocked()},
          {"tracks", tracksLocked()},
          {"goal_m", goal ? xyz(*goal) : json(nullptr)},
          {"plan", live_plan ? json{{"trajectory", server::curveJson(v.trajectory())},
                                    {"search", server::curveJson(v.searchTrajectory())}}
                             : json{{"trajectory", nullptr}, {"search", nullptr}}},
          {"predictions", server::predictionsJson(v.predictedObstacles())},
          {"sim",
           {{"note", "ground truth of the simulator"},
            {"clearance_to_people_m", finite(clearance.to_people_m)},
            {"min_clearance_to_people_m", finite(flight_->minPersonClearance())},
            {"collided", flight_->collided()}}}};
}

json Agent::map() const {
  std::shared_ptr<const json> m;
  {
    std::lock_guard lock(m_);
    if (!map_ || map_t_ != flight_->time()) {
      map_ = std::make_shared<const json>(server::occupiedCellsJson(flight_->localMap()));
      map_t_ = flight_->time();
    }
    m = map_;
  }
  return *m;
}

json Agent::state() const {
  std::shared_ptr<const json> t;
  json extra;
  {
    std::lock_guard lock(m_);
    t = telemetryCachedLocked();
    extra = stateExtrasLocked();
  }
  json j = *t;
  j.erase("type");
  j.update(extra);
  return j;
}

json Agent::stateExtrasLocked() const {
  json j;
  j["time_s"] = flight_->time();
  j["speed_mps"] = flight_->state().velocity_mps.norm();
  j["battery"] = {{"percent", flight_->battery().percent},
                  {"power_w", flight_->battery().power_w},
                  {"simulated", true}};
  j["failsafes"] = exec_->failsafesJson();
  j["store"] = store_ ? json{{"ok", !store_failed_}} : json(nullptr);
  j["maneuver"] = exec_->maneuver().empty() ? json(nullptr) : json(exec_->maneuver());
  j["provider"] = provider_->name();
  j["scenario"] = scenario_.name;
  j["sim_speed"] = config_.sim_speed;
  j["last_event_id"] = hub_.lastId();
  j["busy"] = exec_->running();
  j["voice"] = transcriber_ ? json(transcriber_->name()) : json(nullptr);
  return j;
}

json Agent::worldStatic() const {
  json obstacles = json::array();
  for (const auto& o : scenario_.statics)
    obstacles.push_back({{"name", o.name}, {"class", sim::to_string(o.cls)}, {"box", box(o.box)}});
  json landmarks = json::array();
  for (const auto& l : scenario_.landmarks)
    landmarks.push_back(
        {{"name", l.name}, {"position_m", xyz(l.position_m)}, {"description", l.description}});
  const auto& info = exec_->world();
  return {
      {"scenario", scenario_.name},
      {"description", scenario_.description},
      {"floor", box(scenario_.floor)},
      {"geofence", box(info.geofence)},
      {"geofence_margin_m", info.geofence_margin_m},
      {"min_altitude_m", info.min_altitude_m},
      {"max_altitude_m", info.maxAltitude()},
      {"max_speed_mps", info.max_speed_mps},
      {"camera",
       {{"hfov_deg", scenario_.camera.hfov_deg}, {"max_range_m", scenario_.camera.max_range_m}}},
      {"obstacles", obstacles},
      {"landmarks", landmarks}};
}

json Agent::world() const {
  json w = world_static_;  // built once; only what moves is read under the lock
  json people = json::array();
  std::lock_guard lock(m_);
  for (const auto& p : flight_->world().people())
    people.push_back({{"position_m", xy(p.position_m)},
                      {"velocity_mps", xy(p.velocity_mps)},
                      {"heading_deg", deg(p.heading_rad)}});
  w["t_s"] = flight_->time();
  w["home_m"] = xyz(exec_->snapshot().home_m);
  w["tracks"] = tracksLocked();
  w["simulated_people"] = {
      {"note", "ground truth of the simulator, for drawing; the planner never sees it"},
      {"people", std::move(people)}};
  return w;
}

json Agent::skills() const {
  return skills_;  // the library and the limits never change while the server runs
}

ApiReply Agent::voice(std::string_view wav) {
  if (!transcriber_)
    return errorReply(503, "transcriber_unavailable",
                      transcriber_error_.empty()
                          ? "voice is off on this server (voice.transcriber is none)"
                          : "voice is off: " + transcriber_error_);
  Audio audio;
  try {
    audio = decodeWav(wav, config_.voice.max_audio_s);
  } catch (const AudioError& e) {
    return errorReply(400, "invalid_audio", e.what());
  }
  std::string transcript;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    transcript = transcriber_->transcribe(audio);
  } catch (const TranscriberError& e) {
    log(std::string("voice: ") + e.what());
    return errorReply(503, "transcriber_unavailable", std::string(e.what()) + ". Nothing moved.");
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // Trim what a recognizer may add around the words.
  while (!transcript.empty() && std::isspace(static_cast<unsigned char>(transcript.back())))
    transcript.pop_back();
  while (!transcript.empty() && std::isspace(static_cast<unsigned char>(transcript.front())))
    transcript.erase(0, 1);
  ApiReply r;
  if (transcript.empty()) {
    r.body = {{"reply", "I didn't catch that; please say it again."}};
  } else {
    r = chat(transcript.substr(0, config_.limits.max_text_chars), "voice");
  }
  r.body["transcript"] = transcript;
  r.body["transcriber"] = transcriber_->name();
  r.body["audio_s"] = audio.seconds();
  r.body["transcription_ms"] = ms;
  return r;
}

ApiReply Agent::chat(const std::string& text, const std::string& source) {
  ChatContext ctx;
  {
    std::lock_guard lock(m_);
    publishLocked(json{
        {"type", "user_message"}, {"t_s", flight_->time()}, {"text", text}, {"source", source}});
    ctx = contextLocked();
  }
  // A stop request never waits for (or depends on) a language model. The builtin
  // interpreter reads only the world's description (fixed at the start) and the
  // context copied above, so it runs outside the lock: the flight loop and the
  // other requests go on meanwhile.
  const skills::Interpretation in =
      skills::interpret(text, exec_->world(), ctx.vehicle, ctx.limits);
  {
    std::lock_guard lock(m_);
    if (in.stop) {
      ApiReply r;
      const json brief = missionBriefLocked();
      std::string reply;
      if (exec_->running()) {
        exec_->cancel("stopped by the user");
        reply = "Stopping: braking and hovering.";
      } else {
        reply = exec_->landed() ? "Nothing is running; I am on the ground."
                                : "Nothing is running; I am hovering.";
      }
      publishLocked(json{{"type", "reply"},
                         {"t_s", flight_->time()},
                         {"message", reply},
                         {"provider", "builtin"}});
      publishLocked(exec_->takeEvents());
      r.body = {{"reply", reply}, {"stopped", true}};
      if (!brief.is_null()) r.body["mission"] = {{"id", brief["id"]}, {"status", "cancelled"}};
      return r;
    }
    if (exec_->running()) {
      const std::string reply = "I am busy with mission " + running_id_ +
                                "; say stop to end it, or wait until it is done.";
      publishLocked(
          json{{"type", "reply"}, {"t_s", flight_->time()}, {"message", reply}, {"error", "busy"}});
      ApiReply r = errorReply(409, "busy", reply);
      r.body["reply"] = reply;
      r.body["mission"] = {{"id", running_id_}, {"status", "running"}};
      return r;
    }
  }
  // The provider may take seconds: the world keeps flying meanwhile.
  ChatOutcome out;
  try {
    out = provider_->chat(text, ctx);
  } catch (const ProviderError& e) {
    std::lock_guard lock(m_);
    log(std::string("chat: ") + e.what());
    publishLocked(json{{"type", "reply"},
                       {"t_s", flight_->time()},
                       {"message", e.what()},
                       {"error", "llm_unavailable"},
                       {"provider", provider_->name()}});
    ApiReply r = errorReply(503, "llm_unavailable", e.what());
    r.body["reply"] = e.what();
    return r;
  }
  std::lock_guard lock(m_);
  if (out.stop) {
    std::string reply = out.reply;
    if (exec_->running()) exec_->cancel("stopped by the user");
    publishLocked(json{{"type", "reply"},
                       {"t_s", flight_->time()},
                       {"message", reply},
                       {"provider", provider_->name()}});
    publishLocked(exec_->takeEvents());
    ApiReply r;
    r.body = {{"reply", reply}, {"stopped", true}};
    return r;
  }
  if (!out.script) {
    json ev = {{"type", "reply"},
               {"t_s", flight_->time()},
               {"message", out.reply},
               {"provider", provider_->name()},
               {"repairs", out.repairs}};
    if (!out.problems.empty()) {
      ev["error"] = "validation_failed";
      publishLocked(ev);
      ApiReply r =
          errorReply(422, "validation_failed", "the language model did not produce a valid script",
                     problemsJson(out.problems));
      r.body["reply"] = out.reply;
      r.body["repairs"] = out.repairs;
      return r;
    }
    publishLocked(ev);
    ApiReply r;
    r.body = {{"reply", out.reply}, {"repairs", out.repairs}};
    return r;
  }
  ApiReply r = startLocked(*out.script, source, text, out.reply);
  r.body["reply"] = out.reply;
  r.body["repairs"] = out.repairs;
  if (r.status == 201) r.status = 200;
  return r;
}

ApiReply Agent::submitMission(const json& script) {
  std::lock_guard lock(m_);
  return startLocked(script, "api", "", "");
}

ApiReply Agent::startLocked(const json& script, const std::string& source,
                            const std::string& request, const std::string& reply) {
  auto refuse = [&](ApiReply r) {
    if (!reply.empty() || source != "api")
      publishLocked(json{{"type", "reply"},
                         {"t_s", flight_->time()},
                         {"message", r.body["error"]["message"]},
                         {"error", r.body["error"]["code"]}});
    return r;
  };
  if (exec_->running())
    return refuse(
        errorReply(409, "busy", "mission " + running_id_ + " is running; cancel it first or wait"));
  const auto v =
      skills::validateScript(script, exec_->world(), exec_->snapshot(), config_.limits.script);
  if (!v.ok())
    return refuse(errorReply(422, "validation_failed",
                             "the script is invalid (" + std::to_string(v.problems.size()) +
                                 " problem" + (v.problems.size() == 1 ? "" : "s") +
                                 "); nothing moved",
                             problemsJson(v.problems)));
  const std::string id = "m-" + std::to_string(next_mission_);
  MissionRecord rec;
  rec.id = id;
  rec.source = source;
  rec.request = request;
  rec.created_at = utcNow();
  rec.script = script;
  records_.push_back(std::move(rec));
  if (store_) {
    // Stored before anything about it is streamed.
    try {
      store_->saveMission(id, next_mission_, "running", records_.back().toJson(false));
    } catch (const StoreError& e) {
      if (!store_failed_) log(std::string("store: ") + e.what() + "; flying on without it");
      store_failed_ = true;
    }
  }
  if (!exec_->start(id, v.steps)) {
    if (store_) store_->saveMission(id, next_mission_, "refused", records_.back().toJson(false));
    records_.pop_back();
    const std::string why = exec_->whyNotReady();
    return refuse(errorReply(409, "wrong_state",
                             "the vehicle cannot start a mission now: " +
                                 (why.empty() ? std::string("it is not ready") : why)));
  }
  ++next_mission_;
  running_id_ = id;
  while (records_.size() > static_cast<std::size_t>(config_.limits.max_missions_kept) &&
         records_.front().id != id)
    records_.pop_front();
  if (!reply.empty())
    publishLocked(json{{"type", "reply"},
                       {"t_s", flight_->time()},
                       {"message", reply},
                       {"provider", provider_->name()},
                       {"mission_id", id}});
  publishLocked(json{{"type", "mission_created"},
                     {"t_s", flight_->time()},
                     {"mission_id", id},
                     {"message", ""},
                     {"data", {{"script", script}, {"source", source}}}});
  publishLocked(exec_->takeEvents());
  log("mission " + id + " started (" + source + ", " + std::to_string(v.steps.size()) + " steps)");
  ApiReply r;
  r.status = 201;
  r.body = {{"script", script},
            {"mission",
             {{"id", id},
              {"status", skills::to_string(exec_->running() ? skills::MissionStatus::kRunning
                                                            : exec_->status())},
              {"steps_total", v.steps.size()},
              {"expected_duration_s", v.expected_duration_s}}}};
  return r;
}

ApiReply Agent::cancelMission(const std::string& id) {
  std::lock_guard lock(m_);
  MissionRecord* rec = findLocked(id);
  if (!rec) return errorReply(404, "not_found", "no mission " + id);
  if (running_id_ != id || !exec_->running())
    return errorReply(
        409, "not_running",
        "mission " + id + " is not running (" + skills::to_string(rec->report.status) + ")");
  exec_->cancel("cancelled by the user");
  publishLocked(exec_->takeEvents());
  ApiReply r;
  r.body = {{"mission", {{"id", id}, {"status", skills::to_string(rec->report.status)}}}};
  return r;
}

ApiReply Agent::emergencyStop() {
  std::lock_guard lock(m_);
  const std::string id = running_id_;
  exec_->emergencyStop();
  publishLocked(exec_->takeEvents());
  log("emergency stop" + (id.empty() ? std::string() : " (mission " + id + ")"));
  ApiReply r;
  r.body = {{"stopped", true},
            {"action", config_.estop_action},
            {"mission", id.empty() ? json(nullptr) : json{{"id", id}, {"status", "stopped"}}}};
  return r;
}

ApiReply Agent::missions() const {
  std::lock_guard lock(m_);
  json list = json::array();
  for (auto it = records_.rbegin(); it != records_.rend(); ++it) {
    json j = it->toJson(false);
    if (it->id == running_id_) {
      j["status"] = "running";
      j["step"] = exec_->currentStep();
    }
    list.push_back(std::move(j));
  }
  ApiReply r;
  r.body = {{"missions", list}};
  return r;
}

ApiReply Agent::mission(const std::string& id) const {
  std::lock_guard lock(m_);
  const MissionRecord* rec = findLocked(id);
  std::optional<MissionRecord> stored;
  if (!rec && store_) {
    if (auto j = store_->mission(id)) rec = &stored.emplace(MissionRecord::fromJson(*j));
  }
  // A stored record that never started (refused) is no mission.
  if (!rec || (stored && stored->report.status == skills::MissionStatus::kIdle))
    return errorReply(404, "not_found", "no mission " + id);
  ApiReply r;
  r.body = rec->toJson(true);
  if (store_) r.body["events"] = store_->missionEvents(id, kMaxEventsPerMission);
  if (rec->id == running_id_) {
    r.body["status"] = "running";
    r.body["step"] = exec_->currentStep();
    r.body["result"] = nullptr;
  }
  return r;
}

Agent::LoopSamples Agent::takeLoopSamples() {
  std::lock_guard s(samples_m_);
  sampling_ = true;
  LoopSamples out;
  std::swap(out, samples_);
  samples_.nice = out.nice;  // a property of the thread, not of the samples taken
  return out;
}

Agent::Truth Agent::truth() const {
  std::lock_guard lock(m_);
  Truth t;
  t.position_m = flight_->world().uav().position_m;
  t.landed = exec_->landed();
  t.collided = flight_->collided();
  t.min_person_clearance_m = flight_->minPersonClearance();
  t.time_s = flight_->time();
  t.distance_m = flight_->distanceFlown();
  t.mission_running = exec_->running();
  return t;
}

}  // namespace sf::server
