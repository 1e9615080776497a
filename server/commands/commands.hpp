#pragma once
// The `safeflight` subcommands. Each takes its arguments (after the subcommand
// name) and returns the process exit code.

#include <string>
#include <vector>

namespace sf::commands {

using Args = std::vector<std::string>;

int render(const Args& args);
int serve(const Args& args);
/// Asks a running serve() to return (as SIGINT does). Safe from any thread.
void stopServing();
int bench(const Args& args);
/// `safeflight bench chat-latency` (here, not in bench/: it needs the server).
int chatLatencyBench(const Args& args);
/// `safeflight bench load`: concurrent REST clients during a mission.
int loadBench(const Args& args);
/// `safeflight bench voice`: the offline recognizer on synthesized commands.
int voiceBench(const Args& args);
/// A mission headless in lockstep (skills issue).
int run(const Args& args);
/// A skill script's validation result.
int validate(const Args& args);

}  // namespace sf::commands
