#include "server/agent/agent.hpp"

#include "server/agent/confirmation.hpp"
#include "server/agent/log.hpp"
#include "skills/feedback.hpp"
#include "skills/interpreter.hpp"

#include <cctype>
#include <chrono>
#include <cmath>
#include <functional>

namespace sf::server {

using nlohmann::json;

namespace {

constexpr std::size_t kHubCapacity = 10000;  // the stream's buffer (EventHub's default)

json xyz(const Eigen::Vector3d& p) {
  return {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}};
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

Eigen::Vector3d vec3(const json& j, const Eigen::Vector3d& fallback) {
  if (!j.is_array() || j.size() != 3) return fallback;
  for (const auto& v : j)
    if (!v.is_number()) return fallback;
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

/// The vehicle's last state in the store, when it was this scenario's.
std::optional<json> savedFor(const MissionBook& book, const sim::Scenario& scenario) {
  auto v = book.savedVehicle();
  if (v && v->value("scenario", "") != scenario.name) v.reset();
  return v;
}

vehicle::SimVehicleOptions vehicleOptions(const ServerConfig& config, const sim::Scenario& scenario,
                                          const std::optional<json>& saved) {
  vehicle::SimVehicleOptions o;
  o.seed = config.seed;
  o.start_landed = true;
  o.battery = config.safety.battery;
  if (saved) {
    // Where it was last seen; in the air only if it was flying and the flight
    // controller's server-loss action is to hold.
    const Eigen::Vector3d p = vec3((*saved)["position_m"], scenario.start.position_m);
    o.start_position_m = p;
    o.start_yaw_rad = saved->value("yaw_rad", 0.0);
    o.start_landed =
        saved->value("landed", true) || config.server_loss_action == "land" || p.z() < 0.1;
  }
  return o;
}

skills::ExecutorParams executorParams(const ServerConfig& config) {
  skills::ExecutorParams ep;
  ep.estop_action =
      config.estop_action == "land" ? skills::EstopAction::kLand : skills::EstopAction::kHold;
  ep.safety = config.safety;
  return ep;
}

}  // namespace

const char* to_string(ErrorCode c) {
  switch (c) {
    case ErrorCode::kMalformedJson:
      return "malformed_json";
    case ErrorCode::kInvalidRequest:
      return "invalid_request";
    case ErrorCode::kPayloadTooLarge:
      return "payload_too_large";
    case ErrorCode::kInvalidAudio:
      return "invalid_audio";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kWrongState:
      return "wrong_state";
    case ErrorCode::kNotRunning:
      return "not_running";
    case ErrorCode::kValidationFailed:
      return "validation_failed";
    case ErrorCode::kLlmUnavailable:
      return "llm_unavailable";
    case ErrorCode::kTranscriberUnavailable:
      return "transcriber_unavailable";
  }
  return "error";
}

ApiReply errorReply(ErrorCode code, const std::string& message, json details) {
  ApiReply r;
  r.error = code;
  r.body = {{"error",
             {{"code", to_string(code)}, {"message", message}, {"details", std::move(details)}}}};
  return r;
}

Agent::Agent(const ServerConfig& config, const sim::Scenario& scenario,
             std::unique_ptr<Provider> provider)
    : config_(config),
      scenario_(scenario),
      provider_(std::move(provider)),
      book_(config.data_dir, static_cast<std::size_t>(config.limits.max_missions_kept)),
      // The store first: a restarted server finds the vehicle where it was.
      saved_vehicle_(savedFor(book_, scenario_)),
      loop_(scenario_, vehicleOptions(config_, scenario_, saved_vehicle_), executorParams(config_),
            config_.sim_speed) {
  world_static_ = worldStatic();
  skills_ = {{"skills", skills::libraryJson(&loop_.world())},
             {"script_schema", skills::scriptSchema(&loop_.world(), config_.limits.script)}};
  loop_.call([&](Flight& f) {
    if (!saved_vehicle_) return;
    f.exec.setHome(vec3((*saved_vehicle_)["home_m"], f.exec.snapshot().home_m));
    if ((*saved_vehicle_)["battery_percent"].is_number())
      f.vehicle.setBatteryPercent((*saved_vehicle_)["battery_percent"].get<double>());
  });
  if (book_.stored()) recover(saved_vehicle_);
  loop_.onTick([this](Flight& f, std::vector<skills::MissionEvent>&& events) {
    onTick(f, std::move(events));
  });
  try {
    transcriber_ = makeTranscriber(config_.voice, loop_.world());
  } catch (const TranscriberError& e) {
    transcriber_error_ = e.what();
    log(std::string("voice is off: ") + e.what());
  }
}

Agent::~Agent() {
  stop();
}

void Agent::start() {
  loop_.start();
}

void Agent::stop() {
  loop_.stop();
  if (book_.stored()) loop_.call([&](Flight& f) { saveVehicle(f); });  // for the next start
  hub_.close();
}

void Agent::onTick(Flight& f, std::vector<skills::MissionEvent>&& events) {
  publish(f, events);
  if (book_.stored() && f.vehicle.time() - vehicle_saved_t_ >= 0.5) saveVehicle(f);
}

void Agent::saveVehicle(Flight& f) {
  vehicle_saved_t_ = f.vehicle.time();
  const auto v = f.exec.snapshot();
  book_.saveVehicle({{"scenario", scenario_.name},
                     {"position_m", {v.position_m.x(), v.position_m.y(), v.position_m.z()}},
                     {"yaw_rad", v.yaw_rad},
                     {"landed", !v.flying},
                     {"home_m", {v.home_m.x(), v.home_m.y(), v.home_m.z()}},
                     {"battery_percent", f.vehicle.battery().percent},
                     {"mission", f.exec.running() ? f.exec.report().id : std::string()},
                     {"t_s", f.vehicle.time()}});
}

void Agent::recover(const std::optional<json>& vehicle) {
  const auto snap = loop_.snapshot();
  recovery_.store = true;
  recovery_.vehicle = vehicle.has_value();
  recovery_.position_m = snap->truth.position_m;
  recovery_.landed = snap->truth.landed;
  const auto& v = snap->vehicle;
  const std::string where =
      (v.flying ? "hovering at " : "landed at ") + skills::pointText(v.position_m);
  MissionBook::Restored r = book_.restore(
      kHubCapacity,
      "Mission interrupted: the server stopped during it. After the restart the vehicle is " +
          where + ".");
  recovery_.events = r.tail.size();
  recovery_.last_event_id = r.last_event_id;
  hub_.restore(std::move(r.tail), r.last_event_id);
  hub_.setSink([this](const StreamedEvent& e, const json& event) { book_.persistEvent(e, event); });
  const json listed = book_.list({});
  recovery_.missions = listed.size();
  for (const MissionRecord& rec : r.interrupted) {
    ++recovery_.interrupted;
    publish(json{{"type", "mission_interrupted"},
                 {"t_s", snap->t_s},
                 {"mission_id", rec.id},
                 {"message", rec.report.summary},
                 {"data", {{"status", "interrupted"}, {"reason", rec.report.reason}}}});
    log("mission " + rec.id + " was running when the server stopped: recorded as interrupted");
  }
  log("store " + config_.data_dir + "/safeflight.db: " + std::to_string(recovery_.missions) +
      " missions, " + std::to_string(recovery_.interrupted) + " interrupted, events up to " +
      std::to_string(recovery_.last_event_id) + (vehicle ? ", vehicle " + where : std::string()));
  loop_.call([&](Flight& f) { saveVehicle(f); });
}

void Agent::publish(Flight& f, const std::vector<skills::MissionEvent>& events) {
  for (const auto& e : events) {
    publish(e.toJson());
    if (e.type == "mission_finished") book_.finish(e.mission_id, f.exec.report());
  }
}

void Agent::publish(json event) {
  event["id"] = hub_.publish(event);
  book_.append(event);
}

void Agent::publishReply(const std::string& message, json fields) {
  json e = {{"type", "reply"}, {"t_s", loop_.snapshot()->t_s}, {"message", message}};
  e.update(fields);
  publish(std::move(e));
}

ChatContext Agent::context(const FlightSnapshot& snap) const {
  ChatContext c;
  c.world = &loop_.world();
  c.vehicle = snap.vehicle;
  c.limits = config_.limits.script;
  const auto& v = snap.vehicle;
  char heading[32];
  std::snprintf(heading, sizeof heading, "%.0f", deg(v.yaw_rad));
  c.vehicle_text = std::string(v.flying ? "Flying (hovering) at " : "Landed at ") +
                   skills::pointText(v.position_m) + ", heading " + heading +
                   "° (0° is +x, 90° is +y). Take-off point " + skills::pointText(v.home_m) + ".";
  if (snap.running) c.vehicle_text += " A mission is running.";
  return c;
}

RunningMission Agent::running() const {
  const auto snap = loop_.snapshot();
  return {snap->mission_id, snap->step};
}

json Agent::telemetry() const {
  return loop_.snapshot()->telemetry;
}

json Agent::map() const {
  // The local map belongs to the flight loop: built there, at most once a frame.
  const std::shared_ptr<const json> m = loop_.call([this](Flight& f) {
    if (!map_ || map_t_ != f.vehicle.time()) {
      map_ = std::make_shared<const json>(occupiedCellsJson(f.vehicle.localMap()));
      map_t_ = f.vehicle.time();
    }
    return map_;
  });
  return *m;
}

json Agent::state() const {
  const auto snap = loop_.snapshot();
  json j = snap->telemetry;
  j.erase("type");
  j["time_s"] = snap->t_s;
  j["speed_mps"] = snap->speed_mps;
  j["battery"] = {{"percent", snap->battery.percent},
                  {"power_w", snap->battery.power_w},
                  {"simulated", snap->battery.simulated}};
  j["failsafes"] = snap->failsafes;
  j["store"] = book_.stored() ? json{{"ok", book_.storeOk()}} : json(nullptr);
  j["maneuver"] = snap->maneuver.empty() ? json(nullptr) : json(snap->maneuver);
  j["provider"] = provider_->name();
  j["scenario"] = scenario_.name;
  j["sim_speed"] = config_.sim_speed;
  j["last_event_id"] = hub_.lastId();
  j["busy"] = snap->running;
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
  const auto& info = loop_.world();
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
  const auto snap = loop_.snapshot();
  json w = world_static_;  // built once; what moves comes from the snapshot
  w["t_s"] = snap->t_s;
  w["home_m"] = xyz(snap->vehicle.home_m);
  w["tracks"] = snap->tracks;
  w["simulated_people"] = {
      {"note", "ground truth of the simulator, for drawing; the planner never sees it"},
      {"people", snap->people}};
  return w;
}

json Agent::skills() const {
  return skills_;  // the library and the limits never change while the server runs
}

ApiReply Agent::voice(std::string_view wav) {
  if (!transcriber_)
    return errorReply(ErrorCode::kTranscriberUnavailable,
                      transcriber_error_.empty()
                          ? "voice is off on this server (voice.transcriber is none)"
                          : "voice is off: " + transcriber_error_);
  Audio audio;
  try {
    audio = decodeWav(wav, config_.voice.max_audio_s);
  } catch (const AudioError& e) {
    return errorReply(ErrorCode::kInvalidAudio, e.what());
  }
  trimAndNormalize(audio);
  std::string transcript;
  Transcript heard;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    // The close alternatives worth comparing are those that would fly otherwise
    // from where the vehicle is now.
    const auto snap = loop_.snapshot();
    heard = transcriber_->hear(audio, meaningChanges(loop_.world(), context(*snap).vehicle));
    heard.snr_db = audio.snr_db;
    transcript = heard.text;
  } catch (const TranscriberError& e) {
    log(std::string("voice: ") + e.what());
    return errorReply(ErrorCode::kTranscriberUnavailable,
                      std::string(e.what()) + ". Nothing moved.");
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
    heard.text = transcript;
    r = chat(transcript.substr(0, config_.limits.max_text_chars), "voice", &heard);
  }
  r.body["transcript"] = transcript;
  r.body["transcriber"] = transcriber_->name();
  r.body["audio_s"] = audio.seconds();
  r.body["transcription_ms"] = ms;
  if (heard.confidence >= 0.0) r.body["confidence"] = heard.confidence;
  if (std::isfinite(audio.snr_db)) r.body["snr_db"] = audio.snr_db;
  return r;
}

ApiReply Agent::stopRequested(const std::string& reply, const std::string& provider,
                              bool say_mission) {
  // Only makes things safer: ahead of every queued command.
  return loop_.call(
      [&](Flight& f) {
        ApiReply r;
        std::string said = reply;
        const bool was_running = f.exec.running();
        const std::string id = was_running ? f.exec.report().id : std::string();
        if (was_running) {
          f.exec.cancel("stopped by the user");
          if (said.empty()) said = "Stopping: braking and hovering.";
        } else if (said.empty()) {
          said = f.exec.landed() ? "Nothing is running; I am on the ground."
                                 : "Nothing is running; I am hovering.";
        }
        publishReply(said, {{"provider", provider}});
        publish(f, f.exec.takeEvents());
        r.body = {{"reply", said}, {"stopped", true}};
        if (was_running && say_mission) r.body["mission"] = {{"id", id}, {"status", "cancelled"}};
        return r;
      },
      /*urgent=*/true);
}

ApiReply Agent::answerConfirmation(const std::string& answer) {
  std::optional<Pending> p;
  bool expired = false;
  {
    std::lock_guard lock(pending_m_);
    p = std::exchange(pending_, std::nullopt);
    expired = p && std::chrono::steady_clock::now() > p->expires;
  }
  const double t = loop_.snapshot()->t_s;
  ApiReply r;
  if (!p) {
    const std::string said = "There is nothing waiting for a yes or no.";
    publishReply(said, {{"provider", "builtin"}});
    r.body = {{"reply", said}, {"repairs", 0}};
    return r;
  }
  if (expired) {
    const std::string said =
        "I asked about \"" + p->heard + "\" too long ago, so I dropped it; please say it again.";
    publish(json{{"type", "confirmation_expired"}, {"t_s", t}, {"id", p->id}, {"message", said}});
    publishReply(said, {{"provider", "builtin"}});
    r.body = {
        {"reply", said}, {"repairs", 0}, {"confirmation", {{"id", p->id}, {"answer", "expired"}}}};
    return r;
  }
  publish(json{{"type", "confirmation_answered"},
               {"t_s", t},
               {"id", p->id},
               {"answer", answer},
               {"message",
                answer == "yes" ? "Confirmed: " + p->heard + "." : "Dropped: " + p->heard + "."}});
  if (answer != "yes") {
    const std::string said = "OK, I won't do that.";
    publishReply(said, {{"provider", "builtin"}});
    r.body = {{"reply", said}, {"repairs", 0}, {"confirmation", {{"id", p->id}, {"answer", "no"}}}};
    return r;
  }
  r = loop_.call(
      [&](Flight& f) { return startMission(f, p->script, "voice", p->heard, p->reply); });
  r.body["reply"] = p->reply;
  r.body["script"] = p->script;
  r.body["confirmation"] = {{"id", p->id}, {"answer", "yes"}};
  r.created = false;
  return r;
}

ApiReply Agent::chat(const std::string& text, const std::string& source, const Transcript* heard) {
  const auto snap = loop_.snapshot();
  publish(json{{"type", "user_message"}, {"t_s", snap->t_s}, {"text", text}, {"source", source}});
  const ChatContext ctx = context(*snap);
  // A stop request never waits for (or depends on) a language model.
  const skills::Interpretation in = skills::interpret(text, loop_.world(), ctx.vehicle, ctx.limits);
  if (in.stop) {
    std::lock_guard lock(pending_m_);
    pending_.reset();  // a stop never waits, and drops what was waiting
  }
  if (in.stop) return stopRequested("", "builtin", /*say_mission=*/true);
  if (!in.answer.empty()) return answerConfirmation(in.answer);
  // "where are you", "what is your battery": answered from the vehicle's
  // state, also while a mission runs, without a model.
  if (in.question) {
    publishReply(in.reply, {{"provider", "builtin"}});
    ApiReply r;
    r.body = {{"reply", in.reply}, {"repairs", 0}};
    return r;
  }
  if (snap->running) {
    const std::string reply = "I am busy with mission " + snap->mission_id +
                              "; say stop to end it, or wait until it is done.";
    publishReply(reply, {{"error", "busy"}});
    ApiReply r = errorReply(ErrorCode::kBusy, reply);
    r.body["reply"] = reply;
    r.body["mission"] = {{"id", snap->mission_id}, {"status", "running"}};
    return r;
  }
  // The provider may take seconds: the world keeps flying meanwhile.
  ChatOutcome out;
  try {
    out = provider_->chat(text, ctx);
  } catch (const ProviderError& e) {
    log(std::string("chat: ") + e.what());
    publishReply(e.what(), {{"error", "llm_unavailable"}, {"provider", provider_->name()}});
    ApiReply r = errorReply(ErrorCode::kLlmUnavailable, e.what());
    r.body["reply"] = e.what();
    return r;
  }
  if (out.stop) return stopRequested(out.reply, provider_->name(), /*say_mission=*/false);
  if (!out.script) {
    json fields = {{"provider", provider_->name()}, {"repairs", out.repairs}};
    if (!out.problems.empty()) {
      fields["error"] = "validation_failed";
      publishReply(out.reply, fields);
      ApiReply r = errorReply(ErrorCode::kValidationFailed,
                              "the language model did not produce a valid script",
                              problemsJson(out.problems));
      r.body["reply"] = out.reply;
      r.body["repairs"] = out.repairs;
      return r;
    }
    publishReply(out.reply, fields);
    ApiReply r;
    r.body = {{"reply", out.reply}, {"repairs", out.repairs}};
    return r;
  }
  {
    std::lock_guard lock(pending_m_);
    pending_.reset();  // a new request replaces one waiting for a yes
  }
  if (heard) {
    if (const std::string why = doubtOf(*heard, *out.script, config_.voice, in.left_out);
        !why.empty()) {
      Pending p;
      {
        std::lock_guard lock(pending_m_);
        p.id = "c-" + std::to_string(++pending_count_);
      }
      p.heard = text;
      p.reply = out.reply;
      p.script = *out.script;
      const double timeout = config_.voice.confirm_timeout_s;
      p.expires = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(timeout));
      const std::string said = "I heard \"" + text + "\", but " + why +
                               ". Shall I? Say yes or no (within " +
                               std::to_string(static_cast<int>(std::lround(timeout))) + " s).";
      json c = {{"id", p.id}, {"heard", text}, {"reason", why}, {"expires_in_s", timeout}};
      if (const Alternative* a = closeAlternative(*heard, config_.voice)) {
        // The closest that would fly otherwise, when it is a sentence of the
        // grammar; the word in doubt either way.
        if (a->sentence) c["alternative"] = a->text;
        if (!a->in_doubt.empty()) c["in_doubt"] = a->in_doubt;
      }
      {
        std::lock_guard lock(pending_m_);
        pending_ = std::move(p);
      }
      json e = {{"type", "confirmation_requested"}, {"t_s", snap->t_s}, {"message", said}};
      e.update(c);
      publish(std::move(e));
      publishReply(said, {{"provider", provider_->name()}, {"confirmation", c["id"]}});
      ApiReply r;
      r.body = {
          {"reply", said}, {"repairs", out.repairs}, {"script", *out.script}, {"confirmation", c}};
      return r;
    }
  }
  ApiReply r =
      loop_.call([&](Flight& f) { return startMission(f, *out.script, source, text, out.reply); });
  r.body["reply"] = out.reply;
  r.body["repairs"] = out.repairs;
  r.created = false;  // a chat answers with 200, the mission inside
  return r;
}

ApiReply Agent::submitMission(const json& script) {
  return loop_.call([&](Flight& f) { return startMission(f, script, "api", "", ""); });
}

ApiReply Agent::startMission(Flight& f, const json& script, const std::string& source,
                             const std::string& request, const std::string& reply) {
  auto refuse = [&](ApiReply r) {
    if (!reply.empty() || source != "api")
      publishReply(r.body["error"]["message"], {{"error", r.body["error"]["code"]}});
    return r;
  };
  if (f.exec.running())
    return refuse(errorReply(ErrorCode::kBusy, "mission " + f.exec.report().id +
                                                   " is running; cancel it first or wait"));
  const auto v =
      skills::validateScript(script, f.exec.world(), f.exec.snapshot(), config_.limits.script);
  if (!v.ok())
    return refuse(errorReply(ErrorCode::kValidationFailed,
                             "the script is invalid (" + std::to_string(v.problems.size()) +
                                 " problem" + (v.problems.size() == 1 ? "" : "s") +
                                 "); nothing moved",
                             problemsJson(v.problems)));
  const std::string id = book_.create(source, request, script);  // stored before streamed
  if (!f.exec.start(id, v.steps)) {
    book_.refuse(id);
    const std::string why = f.exec.whyNotReady();
    return refuse(errorReply(ErrorCode::kWrongState,
                             "the vehicle cannot start a mission now: " +
                                 (why.empty() ? std::string("it is not ready") : why)));
  }
  if (!reply.empty()) publishReply(reply, {{"provider", provider_->name()}, {"mission_id", id}});
  publish(json{{"type", "mission_created"},
               {"t_s", f.vehicle.time()},
               {"mission_id", id},
               {"message", ""},
               {"data", {{"script", script}, {"source", source}}}});
  publish(f, f.exec.takeEvents());
  log("mission " + id + " started (" + source + ", " + std::to_string(v.steps.size()) + " steps)");
  ApiReply r;
  r.created = true;
  r.body = {{"script", script},
            {"mission",
             {{"id", id},
              {"status", skills::to_string(f.exec.running() ? skills::MissionStatus::kRunning
                                                            : f.exec.status())},
              {"steps_total", v.steps.size()},
              {"expected_duration_s", v.expected_duration_s}}}};
  return r;
}

ApiReply Agent::cancelMission(const std::string& id) {
  return loop_.call([&](Flight& f) {
    const auto status = book_.status(id);
    if (!status) return errorReply(ErrorCode::kNotFound, "no mission " + id);
    if (!f.exec.running() || f.exec.report().id != id)
      return errorReply(ErrorCode::kNotRunning,
                        "mission " + id + " is not running (" + skills::to_string(*status) + ")");
    f.exec.cancel("cancelled by the user");
    publish(f, f.exec.takeEvents());
    ApiReply r;
    r.body = {{"mission", {{"id", id}, {"status", skills::to_string(*book_.status(id))}}}};
    return r;
  });
}

ApiReply Agent::emergencyStop() {
  // Always accepted, and ahead of every queued command.
  return loop_.call(
      [&](Flight& f) {
        const std::string id = f.exec.running() ? f.exec.report().id : std::string();
        f.exec.emergencyStop();
        publish(f, f.exec.takeEvents());
        log("emergency stop" + (id.empty() ? std::string() : " (mission " + id + ")"));
        ApiReply r;
        r.body = {
            {"stopped", true},
            {"action", config_.estop_action},
            {"mission", id.empty() ? json(nullptr) : json{{"id", id}, {"status", "stopped"}}}};
        return r;
      },
      /*urgent=*/true);
}

ApiReply Agent::missions() const {
  ApiReply r;
  r.body = {{"missions", book_.list(running())}};
  return r;
}

ApiReply Agent::mission(const std::string& id) const {
  auto body = book_.get(id, running());
  if (!body) return errorReply(ErrorCode::kNotFound, "no mission " + id);
  ApiReply r;
  r.body = std::move(*body);
  return r;
}

}  // namespace sf::server
