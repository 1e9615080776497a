// `safeflight run` and `safeflight validate`: a mission headless in lockstep
// with the simulated world, and a script's validation result.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/commands/flight_log.hpp"
#include "app/paths.hpp"
#include "bench/flight.hpp"
#include "server/agent/atomic_file.hpp"
#include "sim/scenario.hpp"
#include "skills/executor.hpp"
#include "skills/interpreter.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

namespace sf::app {

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

int run(const Args& args) {
  cli::ArgParser p(
      "safeflight run --scenario FILE (--script FILE | --say \"TEXT\") [options]",
      "Runs a mission headless in the simulated world, in lockstep (as fast as it\n"
      "computes): a skill script, or a request in plain English read by the builtin\n"
      "interpreter. Prints the feedback as it happens and the result. Exit code 0 only\n"
      "when the mission succeeded; 1 when it failed, was refused or the script is\n"
      "invalid; 3 when the simulator saw a collision.");
  p.option("scenario", "FILE", "scenario JSON file", "scenarios/corridor.json")
      .option("script", "FILE", "skill script (JSON)", "")
      .option("say", "TEXT", "request in plain English", "")
      .option("seed", "N", "seed of the world", "1")
      .option("estop-after", "SECONDS", "press the emergency stop this long after the start", "")
      .option("cancel-after", "SECONDS", "cancel the mission this long after the start", "")
      .flag("estop-lands", "after an emergency stop, land (default: hover)")
      .flag("vary",
            "vary the people's start phases and the UAV's start by the seed, as the benchmarks do")
      .flag("start-flying", "start hovering at the scenario's start instead of landed")
      .flag("look-around", "turn the camera round while in place (docs/planner.md; off)")
      .flag("look-ahead-reach",
            "the way ahead is seen free only where no unseen person could have walked since "
            "(docs/planner.md; off)")
      .flag("look-speed-cap",
            "cap the speed toward space never seen that the camera does not face "
            "(AutopilotParams::look_speed_cap, off; docs/planner.md)")
      .option("turn-back", "WHAT",
              "people lost from view who may have turned back (AutopilotParams::turn_back, off; "
              "docs/planner.md): 'both' planned around and looked for, 'plan', 'look', or 'off'",
              "off")
      .option("dynamic-margin", "M",
              "clearance kept to people's predicted prisms beyond the radii, in place of the "
              "autopilot's 0.1 m (for tuning)",
              "")
      .option("record", "FILE",
              "write the per-frame flight log here (as fly --record; the page replays it)", "")
      .flag("json", "print the events and the report as JSON lines on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const bool has_script = !p.get("script").empty(), has_say = !p.get("say").empty();
  if (has_script == has_say)
    throw cli::UsageError("give exactly one of --script FILE or --say TEXT");
  sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  if (p.has("vary"))
    scenario = bench::varied(scenario, static_cast<std::uint64_t>(p.getInt("seed")));
  vehicle::SimVehicleOptions vo;
  vo.seed = static_cast<std::uint64_t>(p.getInt("seed"));
  vo.start_landed = !p.has("start-flying");
  vo.autopilot.look_around = p.has("look-around");
  vo.autopilot.look_ahead_reach = p.has("look-ahead-reach");
  vo.autopilot.look_speed_cap = p.has("look-speed-cap");
  {
    const std::string tb = p.get("turn-back");
    if (tb != "both" && tb != "plan" && tb != "look" && tb != "off")
      throw cli::UsageError("--turn-back must be both, plan, look or off");
    vo.autopilot.turn_back.plan_around = tb == "both" || tb == "plan";
    vo.autopilot.turn_back.look = tb == "both" || tb == "look";
    vo.autopilot.turn_back.enabled = tb != "off";
  }
  if (!p.get("dynamic-margin").empty()) {
    vo.autopilot.dynamic_margin_m = p.getDouble("dynamic-margin");
    if (vo.autopilot.dynamic_margin_m < 0.0 || vo.autopilot.dynamic_margin_m > 2.0)
      throw cli::UsageError("--dynamic-margin must be in [0, 2] m");
  }
  vehicle::SimVehicle uav(scenario, vo);
  skills::ExecutorParams ep;
  if (p.has("estop-lands")) ep.estop_action = skills::EstopAction::kLand;
  skills::MissionExecutor exec(uav, ep);
  const bool json_out = p.has("json");
  auto say = [&](double t, const std::string& text) {
    if (!json_out && !text.empty()) std::printf("[%6.2f s] %s\n", t, text.c_str());
    std::fflush(stdout);
  };

  nlohmann::json script;
  if (has_say) {
    const skills::Interpretation in =
        skills::interpret(p.get("say"), exec.world(), exec.snapshot());
    if (json_out)
      std::cout << nlohmann::json{{"type", "reply"},
                                  {"message", in.reply},
                                  {"script", in.script ? *in.script : nullptr}}
                       .dump()
                << "\n";
    else
      std::printf("builtin: %s\n", in.reply.c_str());
    if (!in.script) return 1;
    script = *in.script;
  } else {
    const std::string path = paths::resolve(p.get("script"));
    const std::string text = readFile(path);
    const auto r = skills::validateScriptText(text, exec.world(), exec.snapshot());
    if (!r.ok()) {
      std::cerr << path << ": the script is invalid:\n" << skills::toString(r.problems);
      return 1;
    }
    script = nlohmann::json::parse(text);
  }
  const auto r = skills::validateScript(script, exec.world(), exec.snapshot());
  if (!r.ok()) {
    std::cerr << "the script is invalid:\n" << skills::toString(r.problems);
    return 1;
  }
  if (!json_out) std::printf("script: %s\n", script.dump().c_str());
  // The log takes its name only when the mission is over (a page replaying it
  // never reads half a log).
  std::optional<server::AtomicFile> record;
  if (!p.get("record").empty()) {
    record.emplace(p.get("record"));
    record->stream() << flightLogHeader(scenario, vo.seed, "full", vehicle::to_string(vo.detector),
                                        std::nullopt)
                            .dump()
                     << "\n";
  }
  long frames = 0;
  exec.start("m-1", r.steps);
  const double estop_at = p.get("estop-after").empty() ? -1 : p.getDouble("estop-after");
  const double cancel_at = p.get("cancel-after").empty() ? -1 : p.getDouble("cancel-after");
  const double limit = r.expected_duration_s * 3.0 + 120.0;
  auto print = [&](const std::vector<skills::MissionEvent>& events) {
    for (const auto& e : events) {
      if (json_out)
        std::cout << e.toJson().dump() << "\n";
      else
        say(e.t_s, e.message);
    }
  };
  std::vector<skills::MissionEvent> pending;
  // Events of start() itself (instant first steps) are in the first tick's output.
  double settle_until = -1.0;
  while (uav.time() < limit) {
    if (estop_at >= 0 && uav.time() >= estop_at && exec.running()) {
      exec.emergencyStop();
      settle_until = uav.time() + 10.0;
    }
    if (cancel_at >= 0 && uav.time() >= cancel_at && exec.running()) {
      exec.cancel();
      settle_until = uav.time() + 3.0;
    }
    const bool collided_before = uav.collided();
    const auto events = exec.tick();
    print(events);
    if (record) {
      nlohmann::json frame = flightLogFrame(uav.world(), uav.pilot(), uav.events(), frames++);
      frame["activity"] = exec.activity();
      for (const auto& e : events) frame["mission"].push_back(e.message);
      record->stream() << frame.dump() << "\n";
    }
    if (uav.collided() && !collided_before && !json_out) {
      const auto& q = uav.world().uav();
      std::printf("[%6.2f s] simulator: COLLISION at (%.2f, %.2f, %.2f)\n", uav.time(),
                  q.position_m.x(), q.position_m.y(), q.position_m.z());
    }
    if (!exec.running() && (settle_until < 0 || uav.time() >= settle_until)) break;
  }
  if (exec.running()) exec.cancel("the run's time limit was reached");
  print(exec.tick());
  const auto& rep = exec.report();
  const double clearance = uav.minPersonClearance();
  if (json_out) {
    nlohmann::json j = rep.toJson();
    j["type"] = "report";
    j["simulator"] = {
        {"collision", uav.collided()},
        {"min_person_clearance_m", clearance < 1e8 ? nlohmann::json(clearance) : nullptr},
        {"landed", exec.landed()}};
    std::cout << j.dump() << "\n";
  } else {
    std::printf("result: %s%s%s\n", skills::to_string(rep.status), rep.reason.empty() ? "" : ": ",
                rep.reason.c_str());
    if (clearance < 1e8)
      std::printf("simulator: %s, min clearance to people %.2f m\n",
                  uav.collided() ? "COLLISION" : "no collision", clearance);
    else
      std::printf("simulator: %s\n", uav.collided() ? "COLLISION" : "no collision");
  }
  if (record) {
    record->commit();
    if (!json_out) std::printf("log in %s\n", p.get("record").c_str());
  }
  if (uav.collided()) return 3;
  return rep.status == skills::MissionStatus::kSucceeded ? 0 : 1;
}

int validate(const Args& args) {
  cli::ArgParser p("safeflight validate FILE [--scenario FILE] [--flying] [--json]",
                   "Validates a skill script against a world (its geofence and landmarks) and a\n"
                   "vehicle state (landed at the scenario's start, or flying there). Prints every\n"
                   "problem with its path; exit code 0 when the script is valid.");
  p.option("scenario", "FILE", "scenario JSON file", "scenarios/corridor.json")
      .flag("flying", "the vehicle is flying (hovering at the start) instead of landed")
      .flag("json", "print the result as JSON");
  std::vector<std::string> rest;
  std::string file;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--scenario" && i + 1 < args.size()) {
      rest.push_back(a);
      rest.push_back(args[++i]);
    } else if (!a.empty() && a[0] == '-') {
      rest.push_back(a);
    } else if (file.empty()) {
      file = a;
    } else {
      throw cli::UsageError("one script FILE at a time (got '" + file + "' and '" + a + "')");
    }
  }
  if (!p.parse(rest, std::cout)) return 0;
  if (file.empty()) throw cli::UsageError("give the script FILE to validate");
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  const skills::WorldInfo world = skills::worldInfo(vehicle::siteOf(scenario));
  skills::VehicleSnapshot v;
  v.flying = p.has("flying");
  v.position_m = scenario.start.position_m;
  if (!v.flying) v.position_m.z() = 0.0;
  v.yaw_rad = scenario.start.yaw_rad;
  v.home_m = Eigen::Vector3d(v.position_m.x(), v.position_m.y(), 0.0);
  const auto r = skills::validateScriptText(readFile(file), world, v);
  if (p.has("json")) {
    std::cout << r.toJson().dump(2) << "\n";
  } else if (r.ok()) {
    std::printf("%s: valid, %zu steps after expansion, about %.0f s\n", file.c_str(),
                r.steps.size(), r.expected_duration_s);
  } else {
    std::printf("%s: %zu problem%s\n%s", file.c_str(), r.problems.size(),
                r.problems.size() == 1 ? "" : "s", skills::toString(r.problems).c_str());
  }
  return r.ok() ? 0 : 1;
}

}  // namespace sf::app
