#pragma once
// The server's durable memory, in SQLite (Debian's libsqlite3): every
// numbered event as it is published (before any client can read it), every
// mission's record (script, status, result) when it is created and when it
// ends, and the vehicle's last known state. A restarted server reads it back:
// the mission history, the event stream's tail (so Last-Event-ID resumes
// across the restart), and where the vehicle was.
//
// WAL journal with synchronous=NORMAL: what was written survives the process
// being killed at any moment (not a power cut in the last instant).

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace sf::server {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct StoredEvent {
  std::int64_t id = 0;
  std::string type;
  std::string data;  ///< the event as JSON text
};

class MissionStore {
 public:
  /// Opens (creating when missing) the database at `path`; ":memory:" for tests.
  explicit MissionStore(const std::string& path);
  ~MissionStore();
  MissionStore(const MissionStore&) = delete;
  MissionStore& operator=(const MissionStore&) = delete;

  void appendEvent(std::int64_t id, const std::string& mission_id, const std::string& type,
                   const std::string& data);
  /// Inserts or replaces a mission's record (without its events).
  void saveMission(const std::string& id, std::int64_t seq, const std::string& status,
                   const nlohmann::json& record);
  /// The newest `limit` missions' records, oldest first.
  std::vector<nlohmann::json> missions(std::size_t limit) const;
  std::optional<nlohmann::json> mission(const std::string& id) const;
  /// A mission's events (as JSON), in order, at most `limit`.
  std::vector<nlohmann::json> missionEvents(const std::string& id, std::size_t limit) const;
  /// The last `n` events, oldest first.
  std::vector<StoredEvent> lastEvents(std::size_t n) const;
  std::int64_t lastEventId() const;
  std::int64_t lastMissionSeq() const;
  /// Records whose status is "running": missions the server died during.
  std::vector<nlohmann::json> runningMissions() const;

  void saveVehicle(const nlohmann::json& state);
  std::optional<nlohmann::json> vehicle() const;

  /// Deletes all but the newest `keep` events.
  void pruneEvents(std::size_t keep);
  std::int64_t eventCount() const;

 private:
  void exec(const char* sql) const;
  sqlite3_stmt* prepare(const char* sql) const;
  [[noreturn]] void fail(const std::string& what) const;

  sqlite3* db_ = nullptr;
  std::string path_;
  sqlite3_stmt* insert_event_ = nullptr;
  sqlite3_stmt* save_mission_ = nullptr;
  sqlite3_stmt* save_vehicle_ = nullptr;
};

}  // namespace sf::server
