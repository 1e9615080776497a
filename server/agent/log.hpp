#pragma once
// The server's log: one line per call, to stderr unless a test or the server
// installs a sink. Nothing secret is ever passed to it (keys and tokens stay in
// the config and the HTTP headers).

#include <functional>
#include <string>

namespace sf::server {

void log(const std::string& line);
/// Replaces where lines go (nullptr: back to stderr). Thread-safe.
void setLogSink(std::function<void(const std::string&)> sink);

}  // namespace sf::server
