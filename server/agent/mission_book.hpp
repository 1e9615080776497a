#pragma once
// The mission service's records: every mission from its request to its
// result, the events streamed about it, and their persistence (the SQLite
// store and the missions/ folder of the data dir). Thread-safe: the flight
// loop appends events and finishes records while requests list and read them.
// A store that fails is said once and then flown without (the vehicle never
// waits for a disk).

#include "server/agent/event_hub.hpp"
#include "server/agent/store.hpp"
#include "skills/executor.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace sf::server {

/// One mission, from its request to its result.
struct MissionRecord {
  std::string id;
  std::string source;      ///< "chat", "voice" or "api"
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

/// The running mission as the flight loop last saw it (for listings).
struct RunningMission {
  std::string id;
  int step = -1;
};

class MissionBook {
 public:
  /// data_dir empty: records in memory only.
  MissionBook(const std::string& data_dir, std::size_t max_kept);

  bool stored() const { return store_ != nullptr; }
  /// false once a store write failed (the server flies on without it).
  bool storeOk() const;
  /// The vehicle's last saved state, when the store has one.
  std::optional<nlohmann::json> savedVehicle() const;
  void saveVehicle(const nlohmann::json& state);
  /// Every streamed event, before any reader sees it (EventHub's sink).
  void persistEvent(const StreamedEvent& e, const nlohmann::json& event);

  /// What the store had at the start: the stream's tail, the records, and the
  /// missions that were running when the server stopped (now interrupted).
  struct Restored {
    std::vector<StreamedEvent> tail;
    std::int64_t last_event_id = 0;
    std::vector<MissionRecord> interrupted;
  };
  /// Reads the store back; `interrupted_summary` is said of each mission the
  /// server died during.
  Restored restore(std::size_t tail_events, const std::string& interrupted_summary);

  /// A new record (stored as running before anything about it is streamed);
  /// returns its id.
  std::string create(const std::string& source, const std::string& request,
                     const nlohmann::json& script);
  /// The executor did not start it: stored as refused, and forgotten.
  void refuse(const std::string& id);
  /// An event about a mission (event["mission_id"]), as streamed.
  void append(const nlohmann::json& event);
  /// The mission ended: its report stored, and the whole record written to
  /// missions/ID.json (atomically).
  void finish(const std::string& id, const skills::MissionReport& report);

  bool contains(const std::string& id) const;
  /// The report's status of a record, if there is one.
  std::optional<skills::MissionStatus> status(const std::string& id) const;
  /// Newest first; the running one says so with its step.
  nlohmann::json list(const RunningMission& running) const;
  /// One record with its events (from the store when it keeps more); nullopt:
  /// no such mission.
  std::optional<nlohmann::json> get(const std::string& id, const RunningMission& running) const;

 private:
  /// Runs a store write; a failure is logged once and the server flies on.
  void guarded(const std::function<void()>& write);
  MissionRecord* findLocked(const std::string& id);
  const MissionRecord* findLocked(const std::string& id) const;

  const std::string data_dir_;
  const std::size_t max_kept_;
  mutable std::mutex m_;  ///< the records and the store
  std::unique_ptr<MissionStore> store_;
  bool store_failed_ = false;
  std::deque<MissionRecord> records_;  ///< oldest first
  std::int64_t next_seq_ = 1;
};

}  // namespace sf::server
