// The `safeflight` executable: one binary, many subcommands.

#include "bench/bench.hpp"
#include "server/cli.hpp"
#include "server/commands/commands.hpp"
#include "sim/scenario.hpp"

#include <cstring>
#include <exception>
#include <iostream>

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const sf::commands::Args&);
};

constexpr Command kCommands[] = {
    {"serve", "start the HTTP server with a simulated world", sf::commands::serve},
    {"render", "write the UAV camera's depth, RGB and mask images at a time", sf::commands::render},
    {"bench", "run a benchmark (see 'safeflight bench --help')", sf::commands::bench},
    {"fly", "fly a scenario to its goal headless; --record writes a replayable log", sf::bench::flyCommand},
 {"run", "run a mission (skill script or plain English) headless in the simulator",
     sf::commands::run},
    {"validate", "validate a skill script against a world", sf::commands::validate},
    {"map", "fly a scenario with perception and write the global OctoMap (.bt)", sf::bench::mapCommand},
    {"eval-predictor", "prediction error on real pedestrian tracks (ADE/FDE)",
     sf::bench::evalPredictorCommand},
};

void printHelp(std::ostream& out) {
  out << "usage: safeflight COMMAND [options]\n\n"
         "safeflight flies a quadrotor safely among moving people, commanded in plain\n"
         "language. The commands:\n\n";
  for (const auto& c : kCommands) {
    out << "  " << c.name << std::string(16 - std::strlen(c.name), ' ') << c.summary << "\n";
  }
  out << "\nRun 'safeflight COMMAND --help' for a command's options.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    printHelp(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    printHelp(std::cout);
    return 0;
  }
  const sf::commands::Args args(argv + 2, argv + argc);
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(args);
    } catch (const sf::cli::UsageError& e) {
      std::cerr << "safeflight " << name << ": " << e.what() << "\n";
      return 2;
    } catch (const sf::sim::ScenarioError& e) {
      std::cerr << "safeflight " << name << ": scenario error: " << e.what() << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "safeflight " << name << ": " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "safeflight: unknown command '" << name << "'\n\n";
  printHelp(std::cerr);
  return 2;
}
