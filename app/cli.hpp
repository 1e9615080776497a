#pragma once
// A small command-line parser for the `safeflight` subcommands: named options
// (`--name value` or `--name=value`) and flags, with generated --help text and
// clear errors for unknown options, missing values and bad numbers.

#include <map>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace sf::cli {

/// A command line that cannot be used; the message says why.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ArgParser {
 public:
  ArgParser(std::string usage, std::string description);

  /// An option taking a value; `fallback` empty means required.
  ArgParser& option(const std::string& name, const std::string& metavar, const std::string& help,
                    std::optional<std::string> fallback = std::nullopt);
  ArgParser& flag(const std::string& name, const std::string& help);

  /// Parses args (without the program and subcommand names). Returns false when
  /// --help was given (the help has been printed to `out`). Throws UsageError.
  bool parse(const std::vector<std::string>& args, std::ostream& out);

  void printHelp(std::ostream& out) const;

  bool has(const std::string& name) const;
  std::string get(const std::string& name) const;
  double getDouble(const std::string& name) const;
  long long getInt(const std::string& name) const;
  /// A comma-separated list of numbers, e.g. "1,2,3"; throws unless it has `count`.
  std::vector<double> getDoubles(const std::string& name, std::size_t count) const;

 private:
  struct Spec {
    std::string name, metavar, help;
    std::optional<std::string> fallback;
    bool is_flag = false;
  };
  const Spec& spec(const std::string& name) const;

  std::string usage_, description_;
  std::vector<Spec> specs_;
  std::map<std::string, std::string> values_;
};

}  // namespace sf::cli
