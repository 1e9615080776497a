// The `safeflight` executable: one binary, many subcommands.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "sim/scenario.hpp"

#include <cstring>
#include <exception>
#include <iostream>

namespace {

using sf::app::Command;

constexpr Command kCommands[] = {
    {"serve", "start the HTTP server with a simulated world", sf::app::serve},
    {"render", "write the UAV camera's depth, RGB and mask images at a time", sf::app::render},
    {"bench", "run a benchmark (see 'safeflight bench --help')", sf::app::bench},
    {"fly", "fly a scenario to its goal headless; --record writes a replayable log", sf::app::fly},
    {"run", "run a mission (skill script or plain English) headless in the simulator",
     sf::app::run},
    {"validate", "validate a skill script against a world", sf::app::validate},
    {"map", "fly a scenario with perception and write the global OctoMap (.bt)", sf::app::map},
    {"eval-predictor", "prediction error on real pedestrian tracks (ADE/FDE)",
     sf::app::evalPredictor},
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
  const sf::app::Args args(argv + 2, argv + argc);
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
