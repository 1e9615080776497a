#pragma once
// The `safeflight` subcommands. Each takes its arguments (after the subcommand
// name) and returns the process exit code; a bad command line throws
// cli::UsageError, which main() turns into exit code 2.

#include <string>
#include <vector>

namespace sf::app {

using Args = std::vector<std::string>;

/// One entry of a command table: its name, a line for --help, and the call.
struct Command {
  const char* name;
  const char* summary;
  int (*run)(const Args&);
};

int render(const Args& args);
int serve(const Args& args);
/// Asks a running serve() to return (as SIGINT does). Safe from any thread.
void stopServing();
/// `safeflight bench NAME`: one of the benchmarks of app/benchmarks/benchmarks.hpp.
int bench(const Args& args);
/// A mission headless in lockstep.
int run(const Args& args);
/// A skill script's validation result.
int validate(const Args& args);
/// One headless flight to the scenario's goal, optionally recorded for the page.
int fly(const Args& args);
/// Fly a scenario and write the global OctoMap (.bt).
int map(const Args& args);
/// Prediction ADE/FDE on real pedestrian tracks.
int evalPredictor(const Args& args);

}  // namespace sf::app
