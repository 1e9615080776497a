#pragma once
// The agent: the simulated vehicle (world, camera, perception, autopilot),
// the mission executor over it, the LLM provider and the mission history,
// behind one lock, with the world advancing on its own thread paced to the
// wall clock. Every REST operation is a method here returning the status and
// JSON body the HTTP layer sends; every event goes to the EventHub in order.
//
// Whatever a provider proposes, the executor decides: a script is validated
// again against the vehicle as it is when the mission starts, one mission runs
// at a time, and the emergency stop is always accepted.

#include "server/agent/config.hpp"
#include "server/agent/event_hub.hpp"
#include "server/agent/fair_mutex.hpp"
#include "server/agent/provider.hpp"
#include "server/agent/store.hpp"
#include "server/agent/transcriber.hpp"
#include "sim/scenario.hpp"
#include "skills/executor.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace sf::server {

/// A REST answer: status and JSON body.
struct ApiReply {
  int status = 200;
  nlohmann::json body = nlohmann::json::object();
};
/// {"error": {"code", "message", "details"}} with its status.
ApiReply errorReply(int status, const std::string& code, const std::string& message,
                    nlohmann::json details = nlohmann::json::array());

/// One mission, from its request to its result.
struct MissionRecord {
  std::string id;
  std::string source;      ///< "chat" or "api"
  std::string request;     ///< the user's text (chat)
  std::string created_at;  ///< UTC, ISO 8601
  nlohmann::json script;
  std::vector<nlohmann::json> events;  ///< as streamed, with ids
  std::size_t events_dropped = 0;
  skills::MissionReport report;
  nlohmann::json toJson(bool with_events) const;
  /// Reads toJson(false)'s output back (a record from the store).
  static MissionRecord fromJson(const nlohmann::json& j);
};

class Agent {
 public:
  Agent(const ServerConfig& config, const sim::Scenario& scenario,
        std::unique_ptr<Provider> provider);
  ~Agent();
  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  /// Starts and stops the world's thread (stop also closes the event hub).
  void start();
  void stop();

  /// `source` is "chat" or "voice" (said in the user_message event).
  ApiReply chat(const std::string& text, const std::string& source = "chat");
  /// WAV bytes: transcribed, then handled as chat() with the transcript.
  ApiReply voice(std::string_view wav);
  ApiReply submitMission(const nlohmann::json& script);
  ApiReply cancelMission(const std::string& id);
  ApiReply emergencyStop();
  ApiReply missions() const;
  ApiReply mission(const std::string& id) const;
  nlohmann::json state() const;
  nlohmann::json world() const;
  nlohmann::json skills() const;
  /// Frequent: pose, velocity, mode, mission, tracks, the plan and the
  /// predictions (for drawing), the simulator's clearance. Built once per
  /// frame, however many streams ask.
  nlohmann::json telemetry() const;
  /// The static map's occupied cells near flight altitude (for drawing).
  nlohmann::json map() const;

  EventHub& hub() { return hub_; }
  const ServerConfig& config() const { return config_; }
  std::string providerName() const { return provider_->name(); }

  /// Ground truth of the simulated world, for tests and the report (never used
  /// to fly).
  struct Truth {
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
    bool landed = true;
    bool collided = false;
    double min_person_clearance_m = 1e9;
    double time_s = 0.0;
    double distance_m = 0.0;
    bool mission_running = false;
  };
  Truth truth() const;

  /// What the start found in the store (none without a data_dir).
  struct Recovery {
    bool store = false;
    std::size_t missions = 0;     ///< records read back
    std::size_t interrupted = 0;  ///< of which were running when the server stopped
    std::size_t events = 0;       ///< events back in the stream's buffer
    std::int64_t last_event_id = 0;
    bool vehicle = false;                                  ///< the vehicle's last state was found
    Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< where the vehicle was put
    bool landed = true;
  };
  Recovery recovery() const { return recovery_; }

  /// The flight loop's timing, per tick since the last call (for the load
  /// benchmark): waiting for the lock, the tick's work, and how late the tick
  /// started against the wall-clock schedule; milliseconds. Nothing is recorded
  /// before the first call, so a server that is never benchmarked keeps none.
  struct LoopSamples {
    std::vector<double> lock_wait_ms, tick_ms, late_ms;
    int nice = 0;  ///< the loop thread's nice value (−5 where the process may raise it)
  };
  LoopSamples takeLoopSamples();

 private:
  void recoverLocked(const std::optional<nlohmann::json>& vehicle);
  void saveVehicleLocked();
  void persistEvent(const StreamedEvent& e, const nlohmann::json& event);
  void loop();
  void tickLocked();
  void publishLocked(const std::vector<skills::MissionEvent>& events);
  void publishLocked(nlohmann::json event);
  ApiReply startLocked(const nlohmann::json& script, const std::string& source,
                       const std::string& request, const std::string& reply);
  MissionRecord* findLocked(const std::string& id);
  const MissionRecord* findLocked(const std::string& id) const;
  void finishRecordLocked(MissionRecord& r);
  ChatContext contextLocked() const;
  std::string vehicleTextLocked() const;
  nlohmann::json missionBriefLocked() const;
  nlohmann::json tracksLocked() const;
  nlohmann::json telemetryLocked() const;
  nlohmann::json stateExtrasLocked() const;
  nlohmann::json worldStatic() const;

  const ServerConfig config_;
  const sim::Scenario scenario_;
  std::unique_ptr<Provider> provider_;
  std::unique_ptr<Transcriber> transcriber_;  ///< nullptr: voice is off
  std::string transcriber_error_;             ///< why it is off, when it failed to load
  EventHub hub_;

  mutable FairMutex m_;  ///< the vehicle, executor and records: flight loop and requests, in turn
  // Telemetry and map of the last frame, built once (under the lock) for every
  // request that asks, and copied out after the lock is let go.
  std::shared_ptr<const nlohmann::json> telemetryCachedLocked() const;
  mutable std::shared_ptr<const nlohmann::json> telemetry_, map_;
  nlohmann::json world_static_;  ///< the scenario's part of /world, built at the start
  nlohmann::json skills_;        ///< /skills: the library and the script schema
  mutable double telemetry_t_ = -1.0, map_t_ = -1.0;
  std::unique_ptr<MissionStore> store_;  ///< nullptr without a data_dir
  bool store_failed_ = false;            ///< a write failed: said once, then flying on
  Recovery recovery_;
  double vehicle_saved_t_ = -1e9;
  std::unique_ptr<vehicle::SimVehicle> flight_;
  std::unique_ptr<skills::MissionExecutor> exec_;
  std::deque<MissionRecord> records_;  ///< oldest first
  std::string running_id_;             ///< the record the executor's mission writes to
  int next_mission_ = 1;

  std::mutex samples_m_;
  LoopSamples samples_;
  bool sampling_ = false;  ///< set by the first takeLoopSamples()
  std::thread thread_;
  std::mutex run_m_;
  std::condition_variable run_cv_;
  bool stopping_ = false;
};

}  // namespace sf::server
