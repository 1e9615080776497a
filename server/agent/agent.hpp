#pragma once
// The agent: the services behind the REST API, composed.
//   - the flight loop (flight_loop.hpp) owns the vehicle and the executor on
//     its own thread; requests read its snapshot or send it commands;
//   - the mission service's records and store (mission_book.hpp);
//   - chat and voice: the LLM provider (or the builtin interpreter) and the
//     transcriber turn words into scripts, which start as missions.
// Every operation returns an ApiReply (a body and a typed error); the HTTP
// layer maps it to a status. Every event goes to the EventHub in order.
//
// Whatever a provider proposes, the executor decides: a script is validated
// again against the vehicle as it is when the mission starts (on the loop's
// thread), one mission runs at a time, and the emergency stop is always
// accepted and goes before every other command.

#include "server/agent/config.hpp"
#include "server/agent/event_hub.hpp"
#include "server/agent/flight_loop.hpp"
#include "server/agent/mission_book.hpp"
#include "server/agent/provider.hpp"
#include "server/agent/reply.hpp"
#include "server/agent/transcriber.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace sf::server {

class Agent {
 public:
  Agent(const ServerConfig& config, const sim::Scenario& scenario,
        std::unique_ptr<Provider> provider);
  ~Agent();
  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  /// Starts and stops the flight loop (stop also closes the event hub).
  void start();
  void stop();

  /// `source` is "chat" or "voice" (said in the user_message event). With
  /// `heard` (a voice request), a motion heard unsurely is asked about first
  /// (docs/voice.md): the reply carries a `confirmation` that a later "yes" or
  /// "no" answers.
  ApiReply chat(const std::string& text, const std::string& source = "chat",
                const Transcript* heard = nullptr);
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
  /// frame by the flight loop, however many streams ask.
  nlohmann::json telemetry() const;
  /// The static map's occupied cells near flight altitude (for drawing).
  nlohmann::json map() const;

  EventHub& hub() { return hub_; }
  const ServerConfig& config() const { return config_; }
  std::string providerName() const { return provider_->name(); }

  using Truth = server::Truth;
  /// Ground truth of the simulated world as of the last frame.
  Truth truth() const { return loop_.snapshot()->truth; }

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

  /// The flight loop's timing per tick since the last call (bench load).
  using LoopSamples = FlightLoop::Samples;
  LoopSamples takeLoopSamples() { return loop_.takeSamples(); }

 private:
  using Flight = FlightLoop::Flight;
  void recover(const std::optional<nlohmann::json>& vehicle);
  /// On the loop's thread: the vehicle's state into the store.
  void saveVehicle(Flight& f);
  void onTick(Flight& f, std::vector<skills::MissionEvent>&& events);
  /// Streams the executor's events (on the loop's thread: a finished mission's
  /// record takes the executor's report).
  void publish(Flight& f, const std::vector<skills::MissionEvent>& events);
  /// Streams one event and adds it to its mission's record.
  void publish(nlohmann::json event);
  /// A `reply` event: what the user is told, with its fields.
  void publishReply(const std::string& message, nlohmann::json fields = nlohmann::json::object());
  /// On the loop's thread: validates against the vehicle now and starts.
  ApiReply startMission(Flight& f, const nlohmann::json& script, const std::string& source,
                        const std::string& request, const std::string& reply);
  /// "yes" or "no" to the pending confirmation.
  ApiReply answerConfirmation(const std::string& answer);
  /// A stop said in words: the running mission is cancelled (an urgent command).
  ApiReply stopRequested(const std::string& reply, const std::string& provider, bool say_mission);
  ChatContext context(const FlightSnapshot& snap) const;
  nlohmann::json worldStatic() const;
  RunningMission running() const;

  const ServerConfig config_;
  const sim::Scenario scenario_;
  std::unique_ptr<Provider> provider_;
  std::unique_ptr<Transcriber> transcriber_;  ///< nullptr: voice is off
  std::string transcriber_error_;             ///< why it is off, when it failed to load
  EventHub hub_;
  MissionBook book_;
  Recovery recovery_;
  std::optional<nlohmann::json> saved_vehicle_;
  mutable FlightLoop loop_;      ///< const requests send it commands too (map)
  nlohmann::json world_static_;  ///< the scenario's part of /world, built at the start
  nlohmann::json skills_;        ///< /skills: the library and the script schema

  /// A voice request's script waiting for a "yes" (one at a time; a newer
  /// request, a stop or its expiry drops it).
  struct Pending {
    std::string id, heard, reply;
    nlohmann::json script;
    std::chrono::steady_clock::time_point expires;
  };
  std::mutex pending_m_;
  std::optional<Pending> pending_;
  int pending_count_ = 0;

  // Touched only in the loop's commands (serialized there).
  double vehicle_saved_t_ = -1e9;
  mutable std::shared_ptr<const nlohmann::json> map_;
  mutable double map_t_ = -1.0;
};

}  // namespace sf::server
