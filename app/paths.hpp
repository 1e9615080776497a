#pragma once
// Where the project's data files (scenarios/, web/, prompts/) are found: as given
// when that path exists, else relative to the source tree the binary was built from,
// so `build/safeflight bench render` works from any folder.

#include <filesystem>
#include <string>

namespace sf::paths {

#ifndef SAFEFLIGHT_SOURCE_DIR
#define SAFEFLIGHT_SOURCE_DIR "."
#endif

inline std::string resolve(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty() || fs::exists(path) || fs::path(path).is_absolute()) return path;
  const fs::path in_source = fs::path(SAFEFLIGHT_SOURCE_DIR) / path;
  return fs::exists(in_source) ? in_source.string() : path;
}

}  // namespace sf::paths
