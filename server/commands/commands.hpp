#pragma once
// The `safeflight` subcommands. Each takes its arguments (after the subcommand
// name) and returns the process exit code.

#include <string>
#include <vector>

namespace sf::commands {

using Args = std::vector<std::string>;

int render(const Args& args);
int serve(const Args& args);
int bench(const Args& args);

}  // namespace sf::commands
