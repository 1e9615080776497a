#include "server/agent/flight_loop.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>

#include <sys/resource.h>
#include <unistd.h>

namespace sf::server {

using nlohmann::json;

namespace {

json xyz(const Eigen::Vector3d& p) {
  return {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}};
}
json xy(const Eigen::Vector2d& p) {
  return {{"x", p.x()}, {"y", p.y()}};
}
double deg(double rad) {
  return rad * 180.0 / M_PI;
}

json tracksJson(const vehicle::Vehicle& v) {
  json out = json::array();
  const double t = v.time();
  for (const auto& tr : v.tracks()) {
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

json missionBrief(const skills::MissionExecutor& exec) {
  if (!exec.running()) return nullptr;
  json j = {{"id", exec.report().id}, {"status", skills::to_string(exec.status())}};
  const int step = exec.currentStep();
  const auto& steps = exec.steps();
  j["steps_total"] = steps.size();
  if (step >= 0 && step < static_cast<int>(steps.size())) {
    j["step"] = step;
    j["skill"] = steps[static_cast<std::size_t>(step)].skill;
  }
  return j;
}

/// The page's frame (docs/api.md, "Telemetry").
json telemetryJson(const vehicle::SimVehicle& sim, const skills::MissionExecutor& exec,
                   const json& tracks) {
  const vehicle::Vehicle& v = sim;
  const auto s = v.state();
  const bool landed = exec.landed();
  const auto goal = v.mode() == autopilot::Mode::kIdle ? std::nullopt : v.goal();
  const sim::Clearance clearance = sim.clearance();
  auto finite = [](double x) { return x < 1e8 ? json(x) : json(nullptr); };
  // A plan is drawn while it is being flown, not after (nor on the ground).
  const bool live_plan = !landed && !v.trajectory().empty() && v.trajectory().endTime() > v.time();
  return {{"type", "telemetry"},
          {"t_s", v.time()},
          {"mode", exec.running() ? "mission"
                   : landed       ? "landed"
                                  : "hovering"},
          {"position_m", xyz(s.position_m)},
          {"velocity_mps", xyz(s.velocity_mps)},
          {"yaw_deg", deg(s.yaw_rad)},
          {"autopilot", autopilot::to_string(v.mode())},
          {"mission", missionBrief(exec)},
          {"tracks", tracks},
          {"goal_m", goal ? xyz(*goal) : json(nullptr)},
          {"plan", live_plan ? json{{"trajectory", curveJson(v.trajectory())},
                                    {"search", curveJson(v.searchTrajectory())}}
                             : json{{"trajectory", nullptr}, {"search", nullptr}}},
          {"predictions", predictionsJson(v.predictedObstacles())},
          {"route", live_plan ? pointsJson(v.route()) : json::array()},
          {"way_out", live_plan ? pointsJson(v.wayOut()) : json::array()},
          {"unseen", landed ? json::array() : pointsJson(v.unseenPlaces())},
          {"sim",
           {{"note", "ground truth of the simulator"},
            {"clearance_to_people_m", finite(clearance.to_people_m)},
            {"min_clearance_to_people_m", finite(sim.minPersonClearance())},
            {"collided", sim.collided()}}}};
}

}  // namespace

FlightLoop::FlightLoop(const sim::Scenario& scenario, const vehicle::SimVehicleOptions& vehicle,
                       const skills::ExecutorParams& executor, double sim_speed)
    : vehicle_(std::make_unique<vehicle::SimVehicle>(scenario, vehicle)),
      exec_(std::make_unique<skills::MissionExecutor>(*vehicle_, executor)),
      flight_{*vehicle_, *exec_},
      sim_speed_(sim_speed) {
  publish();
}

FlightLoop::~FlightLoop() {
  stop();
}

void FlightLoop::start() {
  std::lock_guard lk(q_m_);
  if (running_) return;
  if (thread_.joinable()) thread_.join();
  stopping_ = false;
  running_ = true;
  thread_ = std::thread([this] { loop(); });
}

void FlightLoop::stop() {
  {
    std::lock_guard lk(q_m_);
    if (running_) stopping_ = true;
  }
  q_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::shared_ptr<const FlightSnapshot> FlightLoop::snapshot() const {
  std::lock_guard lk(snap_m_);
  return snapshot_;
}

void FlightLoop::enqueue(Task task, bool urgent) {
  bool on_loop = false;
  {
    std::unique_lock lk(q_m_);
    on_loop = running_ && std::this_thread::get_id() == thread_.get_id();
    if (running_ && !on_loop) {
      if (urgent)
        queue_.push_front(std::move(task));
      else
        queue_.push_back(std::move(task));
      lk.unlock();
      q_cv_.notify_all();
      return;
    }
  }
  if (on_loop) {  // a command of the loop's own (a hook that calls back)
    task(flight_);
    return;
  }
  // The loop is not running: here and now.
  std::lock_guard direct(direct_m_);
  task(flight_);
}

void FlightLoop::runCommands() {
  while (true) {
    Task task;
    {
      std::lock_guard lk(q_m_);
      if (queue_.empty()) break;
      task = std::move(queue_.front());
      queue_.pop_front();
    }
    task(flight_);  // what it throws goes to its caller
  }
}

void FlightLoop::publish() {
  auto s = std::make_shared<FlightSnapshot>();
  const vehicle::SimVehicle& v = *vehicle_;
  const skills::MissionExecutor& e = *exec_;
  s->t_s = v.time();
  s->vehicle = e.snapshot();
  s->speed_mps = v.state().velocity_mps.norm();
  s->running = e.running();
  if (e.running()) {
    s->mission_id = e.report().id;
    s->step = e.currentStep();
  }
  s->status = e.status();
  s->maneuver = e.maneuver();
  s->failsafes = e.failsafesJson();
  s->battery = v.battery();
  s->tracks = tracksJson(v);
  s->telemetry = telemetryJson(v, e, s->tracks);
  json people = json::array();
  for (const auto& p : v.world().people())
    people.push_back({{"position_m", xy(p.position_m)},
                      {"velocity_mps", xy(p.velocity_mps)},
                      {"heading_deg", deg(p.heading_rad)}});
  s->people = std::move(people);
  s->truth.position_m = v.world().uav().position_m;
  s->truth.landed = e.landed();
  s->truth.collided = v.collided();
  s->truth.min_person_clearance_m = v.minPersonClearance();
  s->truth.time_s = v.time();
  s->truth.distance_m = v.distanceFlown();
  s->truth.mission_running = e.running();
  std::lock_guard lk(snap_m_);
  snapshot_ = std::move(s);
}

FlightLoop::Samples FlightLoop::takeSamples() {
  std::lock_guard s(samples_m_);
  sampling_ = true;
  Samples out;
  std::swap(out, samples_);
  samples_.nice = out.nice;  // a property of the thread, not of the samples taken
  return out;
}

void FlightLoop::loop() {
  // Ahead of the HTTP workers (which run at nice 10): nice −5 where allowed
  // (CAP_SYS_NICE). Not real-time: a loop that falls behind (a slow or
  // instrumented build) never sleeps, and a SCHED_FIFO thread that never
  // sleeps starves every other thread on its core.
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), -5);
  errno = 0;
  const int nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
  {
    std::lock_guard s(samples_m_);
    samples_.nice = errno == 0 ? nice : 0;
  }
  using clock = std::chrono::steady_clock;
  auto msOf = [](clock::duration d) {
    return std::chrono::duration<double, std::milli>(d).count();
  };
  const auto period = std::chrono::duration_cast<clock::duration>(
      std::chrono::duration<double>(vehicle_->period() / sim_speed_));
  auto next = clock::now();
  while (true) {
    // Commands as they come, between ticks; the tick when it is due.
    {
      std::unique_lock lk(q_m_);
      q_cv_.wait_until(lk, next, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) {
        running_ = false;  // from now on commands run on their callers' threads
        break;
      }
    }
    const auto t0 = clock::now();
    runCommands();  // each publishes what it changed
    if (clock::now() < next) continue;
    const auto t1 = clock::now();
    std::vector<skills::MissionEvent> events = exec_->tick();
    // The state before its events: a client told of one (a mission finished)
    // and asking for the state then sees the tick that made it, not the one
    // before (the hook only streams and stores; it changes nothing flown).
    publish();
    if (on_tick_) on_tick_(flight_, std::move(events));
    const auto t2 = clock::now();
    {
      std::lock_guard s(samples_m_);
      if (sampling_ && samples_.tick_ms.size() < 1000000) {
        samples_.commands_ms.push_back(msOf(t1 - t0));
        samples_.tick_ms.push_back(msOf(t2 - t1));
        samples_.late_ms.push_back(std::max(0.0, msOf(t0 - next)));
      }
    }
    next += period;
    // Behind by more than half a second (a slow machine): do not race to catch
    // up; the world runs slower than the wall clock instead.
    if (clock::now() - next > std::chrono::milliseconds(500)) next = clock::now();
  }
  // Nothing queued is left unanswered.
  std::lock_guard direct(direct_m_);
  runCommands();
}

}  // namespace sf::server
