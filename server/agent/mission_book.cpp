#include "server/agent/mission_book.hpp"

#include "server/agent/atomic_file.hpp"
#include "server/agent/log.hpp"

#include <ctime>
#include <filesystem>

namespace sf::server {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxEventsPerMission = 20000;
constexpr std::size_t kEventsKept = 1000000;  // in the store

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::int64_t missionSeq(const std::string& id) {
  return id.rfind("m-", 0) == 0 ? std::atoll(id.c_str() + 2) : 0;
}

}  // namespace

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

MissionBook::MissionBook(const std::string& data_dir, std::size_t max_kept)
    : data_dir_(data_dir), max_kept_(max_kept) {
  if (data_dir_.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(data_dir_, ec);
  store_ =
      std::make_unique<MissionStore>((std::filesystem::path(data_dir_) / "safeflight.db").string());
}

void MissionBook::guarded(const std::function<void()>& write) {
  if (!store_) return;
  try {
    write();
  } catch (const StoreError& e) {
    if (!store_failed_) log(std::string("store: ") + e.what() + "; flying on without it");
    store_failed_ = true;
  }
}

bool MissionBook::storeOk() const {
  std::lock_guard lock(m_);
  return !store_failed_;
}

std::optional<json> MissionBook::savedVehicle() const {
  std::lock_guard lock(m_);
  return store_ ? store_->vehicle() : std::nullopt;
}

void MissionBook::saveVehicle(const json& state) {
  std::lock_guard lock(m_);
  json s = state;
  s["saved_at"] = utcNow();
  guarded([&] { store_->saveVehicle(s); });
}

void MissionBook::persistEvent(const StreamedEvent& e, const json& event) {
  std::lock_guard lock(m_);
  guarded([&] {
    store_->appendEvent(e.id, event.value("mission_id", ""), e.type, e.data);
    if (e.id % 1000 == 0) store_->pruneEvents(kEventsKept);
  });
}

MissionBook::Restored MissionBook::restore(std::size_t tail_events,
                                           const std::string& interrupted_summary) {
  std::lock_guard lock(m_);
  Restored out;
  if (!store_) return out;
  for (auto& e : store_->lastEvents(tail_events))
    out.tail.push_back({e.id, std::move(e.type), std::move(e.data)});
  out.last_event_id = store_->lastEventId();
  for (const json& j : store_->missions(max_kept_)) records_.push_back(MissionRecord::fromJson(j));
  next_seq_ = store_->lastMissionSeq() + 1;
  // Missions the server died during: recorded as interrupted.
  for (const json& j : store_->runningMissions()) {
    MissionRecord r = MissionRecord::fromJson(j);
    r.report.status = skills::MissionStatus::kInterrupted;
    r.report.reason = "the server stopped during the mission";
    r.report.summary = interrupted_summary;
    store_->saveMission(r.id, missionSeq(r.id), "interrupted", r.toJson(false));
    if (MissionRecord* mem = findLocked(r.id)) *mem = r;
    out.interrupted.push_back(std::move(r));
  }
  return out;
}

std::string MissionBook::create(const std::string& source, const std::string& request,
                                const json& script) {
  std::lock_guard lock(m_);
  MissionRecord rec;
  rec.id = "m-" + std::to_string(next_seq_);
  rec.source = source;
  rec.request = request;
  rec.created_at = utcNow();
  rec.script = script;
  records_.push_back(std::move(rec));
  const MissionRecord& r = records_.back();
  guarded([&] { store_->saveMission(r.id, next_seq_, "running", r.toJson(false)); });
  ++next_seq_;
  while (records_.size() > max_kept_ && records_.front().id != r.id) records_.pop_front();
  return r.id;
}

void MissionBook::refuse(const std::string& id) {
  std::lock_guard lock(m_);
  MissionRecord* r = findLocked(id);
  if (!r) return;
  guarded([&] { store_->saveMission(id, missionSeq(id), "refused", r->toJson(false)); });
  for (auto it = records_.begin(); it != records_.end(); ++it)
    if (it->id == id) {
      records_.erase(it);
      break;
    }
  if (missionSeq(id) == next_seq_ - 1) --next_seq_;  // the next mission takes its id
}

void MissionBook::append(const json& event) {
  const std::string mid = event.value("mission_id", "");
  if (mid.empty()) return;
  std::lock_guard lock(m_);
  if (MissionRecord* r = findLocked(mid)) {
    if (r->events.size() < kMaxEventsPerMission)
      r->events.push_back(event);
    else
      ++r->events_dropped;
  }
}

void MissionBook::finish(const std::string& id, const skills::MissionReport& report) {
  json whole;
  {
    std::lock_guard lock(m_);
    MissionRecord* r = findLocked(id);
    if (!r) return;
    r->report = report;
    guarded([&] {
      store_->saveMission(r->id, missionSeq(r->id), skills::to_string(r->report.status),
                          r->toJson(false));
    });
    log("mission " + r->id + " " + skills::to_string(r->report.status) +
        (r->report.reason.empty() ? "" : ": " + r->report.reason));
    if (data_dir_.empty()) return;
    whole = r->toJson(true);
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = fs::path(data_dir_) / "missions";
  fs::create_directories(dir, ec);
  try {
    writeFileAtomically(dir / (id + ".json"), whole.dump(1) + "\n");
  } catch (const FileError& e) {
    log(e.what());
  }
}

bool MissionBook::contains(const std::string& id) const {
  std::lock_guard lock(m_);
  return findLocked(id) != nullptr;
}

std::optional<skills::MissionStatus> MissionBook::status(const std::string& id) const {
  std::lock_guard lock(m_);
  const MissionRecord* r = findLocked(id);
  if (!r) return std::nullopt;
  return r->report.status;
}

json MissionBook::list(const RunningMission& running) const {
  std::lock_guard lock(m_);
  json list = json::array();
  for (auto it = records_.rbegin(); it != records_.rend(); ++it) {
    json j = it->toJson(false);
    if (it->id == running.id) {
      j["status"] = "running";
      j["step"] = running.step;
    }
    list.push_back(std::move(j));
  }
  return list;
}

std::optional<json> MissionBook::get(const std::string& id, const RunningMission& running) const {
  std::lock_guard lock(m_);
  const MissionRecord* rec = findLocked(id);
  std::optional<MissionRecord> stored;
  if (!rec && store_) {
    if (auto j = store_->mission(id)) rec = &stored.emplace(MissionRecord::fromJson(*j));
  }
  // A stored record that never started (refused) is no mission.
  if (!rec || (stored && stored->report.status == skills::MissionStatus::kIdle))
    return std::nullopt;
  json body = rec->toJson(true);
  if (store_) body["events"] = store_->missionEvents(id, kMaxEventsPerMission);
  if (rec->id == running.id) {
    body["status"] = "running";
    body["step"] = running.step;
    body["result"] = nullptr;
  }
  return body;
}

MissionRecord* MissionBook::findLocked(const std::string& id) {
  for (auto it = records_.rbegin(); it != records_.rend(); ++it)
    if (it->id == id) return &*it;
  return nullptr;
}

const MissionRecord* MissionBook::findLocked(const std::string& id) const {
  for (auto it = records_.rbegin(); it != records_.rend(); ++it)
    if (it->id == id) return &*it;
  return nullptr;
}

}  // namespace sf::server
