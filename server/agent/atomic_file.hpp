#pragma once
// Files a reader may open while they are written (mission records, flight
// logs, plots, images) are written so that the reader sees the old file or the
// whole new one, never a part: the content goes to a temporary file in the same
// folder, which is synced and then renamed over the target (rename(2) is
// atomic within a file system).

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string_view>

namespace sf::server {

/// A file that could not be written; the message names it and says why.
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class AtomicFile {
 public:
  /// Opens the temporary file beside `path`. Throws FileError.
  explicit AtomicFile(std::filesystem::path path, std::ios::openmode mode = std::ios::out);
  /// Without commit() the temporary file is removed and `path` is untouched.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  /// Where the content goes until commit() (for writers that take a path).
  const std::filesystem::path& temporaryPath() const { return tmp_; }
  const std::filesystem::path& path() const { return path_; }
  /// Flushes, syncs and renames the temporary file over `path`. Throws FileError.
  void commit();

 private:
  std::filesystem::path path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

/// For writers that open the file themselves (libpng): `write` is called with
/// a temporary path beside `path`, which then replaces `path`. What `write`
/// throws propagates and leaves `path` untouched. Throws FileError.
void writeAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path& tmp)>& write);

/// `text` as the whole content of `path`, atomically. Throws FileError.
void writeFileAtomically(const std::filesystem::path& path, std::string_view text);

}  // namespace sf::server
