#include "server/agent/atomic_file.hpp"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include <fcntl.h>
#include <unistd.h>

namespace sf::server {

namespace {

std::filesystem::path temporaryBeside(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  return tmp;
}

/// The temporary file synced to disk, then renamed over the target.
void replace(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  // On disk before it takes the name, so that a crash leaves the old file or
  // the whole new one.
  if (const int fd = ::open(tmp.c_str(), O_RDONLY); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw FileError("cannot replace " + path.string() + ": " + why);
  }
}

}  // namespace

AtomicFile::AtomicFile(std::filesystem::path path, std::ios::openmode mode)
    : path_(std::move(path)), tmp_(temporaryBeside(path_)) {
  out_.open(tmp_, mode | std::ios::out | std::ios::trunc);
  if (!out_) throw FileError("cannot write " + path_.string() + ": " + std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  out_.close();
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void AtomicFile::commit() {
  if (committed_) return;
  out_.flush();
  const bool written = static_cast<bool>(out_);
  out_.close();
  if (!written) throw FileError("cannot write " + path_.string() + " (disk full?)");
  committed_ = true;  // the temporary is renamed, or removed by replace()
  replace(tmp_, path_);
}

void writeAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path& tmp)>& write) {
  const std::filesystem::path tmp = temporaryBeside(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  replace(tmp, path);
}

void writeFileAtomically(const std::filesystem::path& path, std::string_view text) {
  AtomicFile f(path);
  f.stream().write(text.data(), static_cast<std::streamsize>(text.size()));
  f.commit();
}

}  // namespace sf::server
