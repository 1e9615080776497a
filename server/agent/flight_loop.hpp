#pragma once
// The flight loop: the one owner of the vehicle and the mission executor. It
// runs on its own thread, paced to the wall clock (× sim_speed), and ticks the
// executor once per camera period. Nothing else touches the vehicle: requests
// read the immutable snapshot the loop publishes after every tick (and after
// every command), or send a command, which runs on the loop's thread between
// ticks; an urgent command (the emergency stop) goes before every queued one.
// Before start() and after stop() a command runs on the caller's thread.

#include "server/agent/drawing.hpp"
#include "skills/executor.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace sf::server {

/// Ground truth of the simulated world, for tests and reports (never used to fly).
struct Truth {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  bool landed = true;
  bool collided = false;
  double min_person_clearance_m = 1e9;
  double time_s = 0.0;
  double distance_m = 0.0;
  bool mission_running = false;
};

/// What the loop publishes after every tick and command; never changed after.
struct FlightSnapshot {
  double t_s = 0.0;
  skills::VehicleSnapshot vehicle;  ///< for validating the next script
  double speed_mps = 0.0;
  bool running = false;    ///< a mission runs
  std::string mission_id;  ///< the running mission's, else empty
  int step = -1;           ///< its current step
  skills::MissionStatus status = skills::MissionStatus::kIdle;
  std::string maneuver;  ///< a failsafe's: "", "return_home", "land"
  nlohmann::json failsafes = nlohmann::json::array();
  vehicle::BatteryState battery;
  nlohmann::json telemetry;  ///< the page's frame: pose, mission, tracks, plan, predictions
  nlohmann::json tracks;     ///< confirmed tracks, as in telemetry
  nlohmann::json people;     ///< the simulator's people (for drawing; never flown by)
  Truth truth;
};

class FlightLoop {
 public:
  /// What commands reach: the vehicle and the executor, on the loop's thread.
  struct Flight {
    vehicle::SimVehicle& vehicle;
    skills::MissionExecutor& exec;
  };
  /// Called on the loop's thread after every tick, with the events it raised.
  using TickHook = std::function<void(Flight&, std::vector<skills::MissionEvent>&&)>;

  FlightLoop(const sim::Scenario& scenario, const vehicle::SimVehicleOptions& vehicle,
             const skills::ExecutorParams& executor, double sim_speed);
  ~FlightLoop();
  FlightLoop(const FlightLoop&) = delete;
  FlightLoop& operator=(const FlightLoop&) = delete;

  /// Set before start().
  void onTick(TickHook hook) { on_tick_ = std::move(hook); }
  void start();
  /// Finishes the command queue, stops the thread, publishes a last snapshot.
  void stop();

  /// Runs fn(Flight&) on the loop's thread and returns its result (exceptions
  /// propagate). `urgent` jumps the queue.
  template <typename Fn>
  auto call(Fn&& fn, bool urgent = false) -> std::invoke_result_t<Fn&, Flight&> {
    using R = std::invoke_result_t<Fn&, Flight&>;
    std::promise<R> done;
    std::future<R> result = done.get_future();
    // The snapshot shows what the command did before its caller hears back.
    enqueue(
        [&](Flight& f) {
          try {
            if constexpr (std::is_void_v<R>) {
              fn(f);
              publish();
              done.set_value();
            } else {
              R r = fn(f);
              publish();
              done.set_value(std::move(r));
            }
          } catch (...) {
            publish();
            done.set_exception(std::current_exception());
          }
        },
        urgent);
    return result.get();
  }

  /// Commands waiting for the loop (for tests and diagnostics).
  std::size_t queued() const {
    std::lock_guard lk(q_m_);
    return queue_.size();
  }
  /// The last published snapshot; never null.
  std::shared_ptr<const FlightSnapshot> snapshot() const;
  /// The world's fixed description (read-only, the same for the whole run).
  const skills::WorldInfo& world() const { return exec_->world(); }
  double period() const { return vehicle_->period(); }

  /// The loop's timing per tick since the last call (for the load benchmark):
  /// running queued commands before the tick, the tick's work, and how late the
  /// tick started against the wall-clock schedule; milliseconds. Nothing is
  /// recorded before the first call.
  struct Samples {
    std::vector<double> commands_ms, tick_ms, late_ms;
    int nice = 0;  ///< the loop thread's nice value (−5 where the process may raise it)
  };
  Samples takeSamples();

 private:
  using Task = std::function<void(Flight&)>;
  void enqueue(Task task, bool urgent);
  /// Runs what is queued (each command publishes what it changed).
  void runCommands();
  void loop();
  void publish();

  std::unique_ptr<vehicle::SimVehicle> vehicle_;
  std::unique_ptr<skills::MissionExecutor> exec_;
  Flight flight_;
  const double sim_speed_;
  TickHook on_tick_;

  mutable std::mutex q_m_;  ///< the queue, the running flag and stopping
  std::condition_variable q_cv_;
  std::deque<Task> queue_;
  bool running_ = false, stopping_ = false;
  std::thread thread_;
  std::mutex direct_m_;  ///< commands on the caller's thread while the loop is not running

  mutable std::mutex snap_m_;
  std::shared_ptr<const FlightSnapshot> snapshot_;

  std::mutex samples_m_;
  Samples samples_;
  bool sampling_ = false;
};

}  // namespace sf::server
