#pragma once
// The benchmarks of docs/benchmarks.md, run as `safeflight bench NAME`: each
// entry parses its options, runs the experiment (bench/ and the server) and
// prints its table (stderr progress, --json on stdout). kBenchmarks is the one
// list: `safeflight bench` dispatches from it and prints its help from it.

#include "app/commands/commands.hpp"

#include <span>

namespace sf::app {

int renderBench(const Args& args);       ///< camera frames per second
int trackingBench(const Args& args);     ///< paper Table 1
int maxSpeedBench(const Args& args);     ///< paper Table 2
int scenesBench(const Args& args);       ///< paper Table 3
int cycleBench(const Args& args);        ///< perception and planning time per cycle
int chatLatencyBench(const Args& args);  ///< POST /api/v1/chat to the first feedback
int voiceBench(const Args& args);        ///< the offline recognizer on synthesized commands
int loadBench(const Args& args);         ///< concurrent REST clients during a mission
int missionsBench(const Args& args);     ///< whole missions, every phase, every scene

/// Every benchmark, in the order `make bench` and --help list them.
std::span<const Command> benchmarks();

}  // namespace sf::app
