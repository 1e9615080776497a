#pragma once
// Benchmarks of docs/benchmarks.md, run as `safeflight bench NAME`.

#include <string>
#include <vector>

namespace sf::bench {

/// `safeflight bench render`: camera frames per second. Returns the exit code.
int renderBench(const std::vector<std::string>& args);
/// `safeflight bench tracking`: paper Table 1.
int trackingBench(const std::vector<std::string>& args);
/// `safeflight bench max-speed`, `scenes`, `cycle`: paper Tables 2 and 3, cycle time.
int maxSpeedBench(const std::vector<std::string>& args);
int scenesBench(const std::vector<std::string>& args);
int cycleBench(const std::vector<std::string>& args);
/// `safeflight eval-predictor`: prediction ADE/FDE on real pedestrian tracks.
int evalPredictorCommand(const std::vector<std::string>& args);
/// `safeflight fly`: one headless flight, optionally recorded.
int flyCommand(const std::vector<std::string>& args);
/// `safeflight map`: fly a scenario and write the global OctoMap (.bt).
int mapCommand(const std::vector<std::string>& args);

}  // namespace sf::bench
