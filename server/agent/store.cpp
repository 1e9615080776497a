#include "server/agent/store.hpp"

#include <sqlite3.h>

#include <memory>

namespace sf::server {

using nlohmann::json;

namespace {

struct Finalize {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, Finalize>;

std::string column(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? reinterpret_cast<const char*>(t) : "";
}

void bindText(sqlite3_stmt* s, int i, const std::string& v) {
  sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
}

}  // namespace

MissionStore::MissionStore(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError("cannot open " + path + ": " + why);
  }
  sqlite3_busy_timeout(db_, 2000);
  try {
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    exec(
        "CREATE TABLE IF NOT EXISTS events (id INTEGER PRIMARY KEY, mission_id TEXT, "
        "type TEXT NOT NULL, data TEXT NOT NULL)");
    exec("CREATE INDEX IF NOT EXISTS events_mission ON events (mission_id, id)");
    exec(
        "CREATE TABLE IF NOT EXISTS missions (id TEXT PRIMARY KEY, seq INTEGER NOT NULL, "
        "status TEXT NOT NULL, record TEXT NOT NULL)");
    exec("CREATE INDEX IF NOT EXISTS missions_seq ON missions (seq)");
    exec("CREATE TABLE IF NOT EXISTS vehicle (k INTEGER PRIMARY KEY CHECK (k = 1), state TEXT)");
    insert_event_ = prepare("INSERT INTO events (id, mission_id, type, data) VALUES (?, ?, ?, ?)");
    save_mission_ =
        prepare("INSERT OR REPLACE INTO missions (id, seq, status, record) VALUES (?, ?, ?, ?)");
    save_vehicle_ = prepare("INSERT OR REPLACE INTO vehicle (k, state) VALUES (1, ?)");
  } catch (...) {
    sqlite3_finalize(insert_event_);
    sqlite3_finalize(save_mission_);
    sqlite3_finalize(save_vehicle_);
    sqlite3_close(db_);
    throw;
  }
}

MissionStore::~MissionStore() {
  sqlite3_finalize(insert_event_);
  sqlite3_finalize(save_mission_);
  sqlite3_finalize(save_vehicle_);
  sqlite3_close(db_);
}

void MissionStore::fail(const std::string& what) const {
  throw StoreError(path_ + ": " + what + ": " + sqlite3_errmsg(db_));
}

void MissionStore::exec(const char* sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : "?";
    sqlite3_free(err);
    throw StoreError(path_ + ": " + why);
  }
}

sqlite3_stmt* MissionStore::prepare(const char* sql) const {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_, sql, -1, &s, nullptr) != SQLITE_OK) fail("prepare");
  return s;
}

void MissionStore::appendEvent(std::int64_t id, const std::string& mission_id,
                               const std::string& type, const std::string& data) {
  sqlite3_stmt* s = insert_event_;
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, id);
  if (mission_id.empty())
    sqlite3_bind_null(s, 2);
  else
    bindText(s, 2, mission_id);
  bindText(s, 3, type);
  bindText(s, 4, data);
  if (sqlite3_step(s) != SQLITE_DONE) fail("insert event");
}

void MissionStore::saveMission(const std::string& id, std::int64_t seq, const std::string& status,
                               const json& record) {
  sqlite3_stmt* s = save_mission_;
  sqlite3_reset(s);
  bindText(s, 1, id);
  sqlite3_bind_int64(s, 2, seq);
  bindText(s, 3, status);
  bindText(s, 4, record.dump(-1, ' ', false, json::error_handler_t::replace));
  if (sqlite3_step(s) != SQLITE_DONE) fail("save mission");
}

std::vector<json> MissionStore::missions(std::size_t limit) const {
  Stmt s(
      prepare("SELECT record FROM (SELECT record, seq FROM missions ORDER BY seq DESC LIMIT ?) "
              "ORDER BY seq"));
  sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(limit));
  std::vector<json> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW)
    out.push_back(json::parse(column(s.get(), 0), nullptr, false));
  return out;
}

std::optional<json> MissionStore::mission(const std::string& id) const {
  Stmt s(prepare("SELECT record FROM missions WHERE id = ?"));
  bindText(s.get(), 1, id);
  if (sqlite3_step(s.get()) != SQLITE_ROW) return std::nullopt;
  return json::parse(column(s.get(), 0), nullptr, false);
}

std::vector<json> MissionStore::missionEvents(const std::string& id, std::size_t limit) const {
  Stmt s(prepare("SELECT data FROM events WHERE mission_id = ? ORDER BY id LIMIT ?"));
  bindText(s.get(), 1, id);
  sqlite3_bind_int64(s.get(), 2, static_cast<sqlite3_int64>(limit));
  std::vector<json> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW)
    out.push_back(json::parse(column(s.get(), 0), nullptr, false));
  return out;
}

std::vector<StoredEvent> MissionStore::lastEvents(std::size_t n) const {
  Stmt s(
      prepare("SELECT id, type, data FROM (SELECT id, type, data FROM events ORDER BY id DESC "
              "LIMIT ?) ORDER BY id"));
  sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(n));
  std::vector<StoredEvent> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW)
    out.push_back({sqlite3_column_int64(s.get(), 0), column(s.get(), 1), column(s.get(), 2)});
  return out;
}

std::int64_t MissionStore::lastEventId() const {
  Stmt s(prepare("SELECT COALESCE(MAX(id), 0) FROM events"));
  return sqlite3_step(s.get()) == SQLITE_ROW ? sqlite3_column_int64(s.get(), 0) : 0;
}

std::int64_t MissionStore::lastMissionSeq() const {
  Stmt s(prepare("SELECT COALESCE(MAX(seq), 0) FROM missions"));
  return sqlite3_step(s.get()) == SQLITE_ROW ? sqlite3_column_int64(s.get(), 0) : 0;
}

std::vector<json> MissionStore::runningMissions() const {
  Stmt s(prepare("SELECT record FROM missions WHERE status = 'running' ORDER BY seq"));
  std::vector<json> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW)
    out.push_back(json::parse(column(s.get(), 0), nullptr, false));
  return out;
}

void MissionStore::saveVehicle(const json& state) {
  sqlite3_stmt* s = save_vehicle_;
  sqlite3_reset(s);
  bindText(s, 1, state.dump());
  if (sqlite3_step(s) != SQLITE_DONE) fail("save vehicle");
}

std::optional<json> MissionStore::vehicle() const {
  Stmt s(prepare("SELECT state FROM vehicle WHERE k = 1"));
  if (sqlite3_step(s.get()) != SQLITE_ROW) return std::nullopt;
  json j = json::parse(column(s.get(), 0), nullptr, false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

void MissionStore::pruneEvents(std::size_t keep) {
  Stmt s(prepare("DELETE FROM events WHERE id <= (SELECT COALESCE(MAX(id), 0) FROM events) - ?"));
  sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(keep));
  if (sqlite3_step(s.get()) != SQLITE_DONE) fail("prune events");
}

std::int64_t MissionStore::eventCount() const {
  Stmt s(prepare("SELECT COUNT(*) FROM events"));
  return sqlite3_step(s.get()) == SQLITE_ROW ? sqlite3_column_int64(s.get(), 0) : 0;
}

}  // namespace sf::server
