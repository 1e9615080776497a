// `safeflight bench NAME`: one table gives both the dispatch and the help.

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"

#include <cstring>
#include <iostream>

namespace sf::app {

std::span<const Command> benchmarks() {
  static constexpr Command kBenchmarks[] = {
      {"render", "frames per second of the simulated RGB-D camera", renderBench},
      {"tracking", "paper Table 1: tracker RMSE, near-wall detection, perception time",
       trackingBench},
      {"max-speed", "paper Table 2: fastest pedestrian avoided, full planner vs static baseline",
       maxSpeedBench},
      {"scenes", "paper Table 3: collision / freezing / success in Scenes I and II", scenesBench},
      {"missions", "whole missions in every scene: success, collisions and clearance by phase",
       missionsBench},
      {"cycle", "time of one perception step and one planning cycle", cycleBench},
      {"chat-latency", "POST /api/v1/chat to the first streamed feedback, builtin provider",
       chatLatencyBench},
      {"voice", "offline speech recognition: word error rate, intended scripts, speed", voiceBench},
      {"load", "concurrent REST clients during a mission: throughput, p99, errors, flight loop",
       loadBench},
  };
  return kBenchmarks;
}

namespace {

void printHelp(std::ostream& out) {
  out << "usage: safeflight bench NAME [options]\n\n"
         "Benchmarks of docs/benchmarks.md. Each prints a table and progress on stderr,\n"
         "and with --json one JSON object on stdout.\n\n"
         "benchmarks:\n";
  for (const Command& b : benchmarks())
    out << "  " << b.name << std::string(14 - std::min<std::size_t>(13, std::strlen(b.name)), ' ')
        << b.summary << "\n";
  out << "\nRun 'safeflight bench NAME --help' for a benchmark's options.\n";
}

}  // namespace

int bench(const Args& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    printHelp(std::cout);
    return args.empty() ? 2 : 0;
  }
  const Args rest(args.begin() + 1, args.end());
  for (const Command& b : benchmarks())
    if (args[0] == b.name) return b.run(rest);
  throw cli::UsageError("unknown benchmark '" + args[0] + "' (see 'safeflight bench --help')");
}

}  // namespace sf::app
