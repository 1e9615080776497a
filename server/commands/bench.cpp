// `safeflight bench NAME`: dispatches to the benchmarks of bench/.

#include "bench/bench.hpp"
#include "server/cli.hpp"
#include "server/commands/commands.hpp"

#include <iostream>

namespace sf::commands {

int bench(const Args& args) {
  static const char* kHelp =
      "usage: safeflight bench NAME [options]\n\n"
      "Benchmarks of docs/benchmarks.md. Each prints a table and progress on stderr,\n"
      "and with --json one JSON object on stdout.\n\n"
      "benchmarks:\n"
      "  render      frames per second of the simulated RGB-D camera\n"
      "  tracking    paper Table 1: tracker RMSE, near-wall detection, perception time\n"
      "  max-speed   paper Table 2: fastest pedestrian avoided, full planner vs static baseline\n"
      "  scenes      paper Table 3: collision / freezing / success in Scenes I and II\n"
      "  cycle       time of one perception step and one planning cycle\n"
      "  chat-latency  POST /api/v1/chat to the first streamed feedback, builtin provider\n"
      "  voice       offline speech recognition: word error rate, intended scripts, speed\n"
      "  load        concurrent REST clients during a mission: throughput, p99, errors, flight loop\n\n"
      "Run 'safeflight bench NAME --help' for a benchmark's options.\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kHelp;
    return args.empty() ? 2 : 0;
  }
  const Args rest(args.begin() + 1, args.end());
  if (args[0] == "render") return sf::bench::renderBench(rest);
  if (args[0] == "tracking") return sf::bench::trackingBench(rest);
  if (args[0] == "max-speed") return sf::bench::maxSpeedBench(rest);
  if (args[0] == "scenes") return sf::bench::scenesBench(rest);
  if (args[0] == "cycle") return sf::bench::cycleBench(rest);
  if (args[0] == "chat-latency") return chatLatencyBench(rest);
  if (args[0] == "voice") return voiceBench(rest);
  if (args[0] == "load") return loadBench(rest);
  throw cli::UsageError("unknown benchmark '" + args[0] + "' (see 'safeflight bench --help')");
}

}  // namespace sf::commands
