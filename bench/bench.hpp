#pragma once
// Benchmarks of docs/benchmarks.md, run as `safeflight bench NAME`.

#include <string>
#include <vector>

namespace sf::bench {

/// `safeflight bench render`: camera frames per second. Returns the exit code.
int renderBench(const std::vector<std::string>& args);

}  // namespace sf::bench
