#include "app/cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <sstream>

namespace sf::cli {

ArgParser::ArgParser(std::string usage, std::string description)
    : usage_(std::move(usage)), description_(std::move(description)) {}

ArgParser& ArgParser::option(const std::string& name, const std::string& metavar,
                             const std::string& help, std::optional<std::string> fallback) {
  specs_.push_back({name, metavar, help, std::move(fallback), false});
  return *this;
}

ArgParser& ArgParser::flag(const std::string& name, const std::string& help) {
  specs_.push_back({name, "", help, std::nullopt, true});
  return *this;
}

const ArgParser::Spec& ArgParser::spec(const std::string& name) const {
  for (const auto& s : specs_)
    if (s.name == name) return s;
  throw std::logic_error("option --" + name + " was never declared");
}

bool ArgParser::parse(const std::vector<std::string>& args, std::ostream& out) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      printHelp(out);
      return false;
    }
    if (a.rfind("--", 0) != 0) throw UsageError("unexpected argument '" + a + "'");
    std::string name = a.substr(2), value;
    bool inline_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name.resize(eq);
      inline_value = true;
    }
    const Spec* s = nullptr;
    for (const auto& candidate : specs_)
      if (candidate.name == name) s = &candidate;
    if (!s) throw UsageError("unknown option --" + name + " (see --help)");
    if (s->is_flag) {
      if (inline_value) throw UsageError("--" + name + " takes no value");
      values_.insert_or_assign(name, std::string(1, '1'));
      continue;
    }
    if (!inline_value) {
      if (i + 1 >= args.size())
        throw UsageError("--" + name + " needs a value (" + s->metavar + ")");
      value = args[++i];
    }
    values_[name] = value;
  }
  for (const auto& s : specs_) {
    if (s.is_flag || values_.count(s.name)) continue;
    if (!s.fallback) throw UsageError("missing required option --" + s.name + " " + s.metavar);
  }
  return true;
}

void ArgParser::printHelp(std::ostream& out) const {
  out << "usage: " << usage_ << "\n\n" << description_ << "\n";
  if (specs_.empty()) return;
  out << "\noptions:\n";
  for (const auto& s : specs_) {
    std::string left = "  --" + s.name + (s.is_flag ? "" : " " + s.metavar);
    out << std::left << std::setw(28) << left;
    if (left.size() >= 28) out << "\n" << std::string(28, ' ');
    out << s.help;
    if (s.fallback && !s.fallback->empty()) out << " (default " << *s.fallback << ")";
    if (!s.is_flag && !s.fallback) out << " (required)";
    out << "\n";
  }
  out << "  --help                    show this help\n";
}

bool ArgParser::has(const std::string& name) const {
  const Spec& s = spec(name);
  return values_.count(name) > 0 || (!s.is_flag && s.fallback && !s.fallback->empty());
}

std::string ArgParser::get(const std::string& name) const {
  const Spec& s = spec(name);
  if (auto it = values_.find(name); it != values_.end()) return it->second;
  return s.fallback.value_or("");
}

double ArgParser::getDouble(const std::string& name) const {
  const std::string v = get(name);
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(x))
    throw UsageError("--" + name + ": '" + v + "' is not a number");
  return x;
}

long long ArgParser::getInt(const std::string& name) const {
  const std::string v = get(name);
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno == ERANGE)
    throw UsageError("--" + name + ": '" + v + "' is not an integer");
  return x;
}

std::vector<double> ArgParser::getDoubles(const std::string& name, std::size_t count) const {
  const std::string v = get(name);
  std::vector<double> out;
  std::stringstream ss(v);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !std::isfinite(x))
      throw UsageError("--" + name + ": '" + item + "' is not a number");
    out.push_back(x);
  }
  if (out.size() != count)
    throw UsageError("--" + name + ": expected " + std::to_string(count) +
                     " comma-separated numbers, got '" + v + "'");
  return out;
}

}  // namespace sf::cli
