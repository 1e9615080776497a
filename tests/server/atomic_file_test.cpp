// Atomic file writes: a reader polling the file while it is rewritten sees one
// whole version or another, never a part; an unfinished write leaves the old
// file and no temporary behind; a folder that does not exist is a clear error.

#include "server/agent/atomic_file.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace sf::server {
namespace {

namespace fs = std::filesystem;

fs::path freshDir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("safeflight_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t filesIn(const fs::path& d) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(d), {}));
}

TEST(AtomicFile, AReaderNeverSeesAPartOfTheFile) {
  const fs::path d = freshDir("atomic");
  const fs::path p = d / "record.json";
  // Versions large enough that a plain write is seen half done.
  auto version = [](int i) { return std::string(200000, static_cast<char>('a' + i % 26)); };
  writeFileAtomically(p, version(0));
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, torn{0};
  std::thread reader([&] {
    while (!done.load()) {
      const std::string s = readAll(p);
      ++reads;
      if (s.size() != 200000 || s.find_first_not_of(s[0]) != std::string::npos) ++torn;
    }
  });
  for (int i = 1; i <= 200; ++i) writeFileAtomically(p, version(i));
  done = true;
  reader.join();
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(torn.load(), 0) << "of " << reads.load() << " reads";
  EXPECT_EQ(readAll(p), version(200));
  EXPECT_EQ(filesIn(d), 1u);  // no temporary left
  fs::remove_all(d);
}

TEST(AtomicFile, AnUnfinishedWriteLeavesTheOldFile) {
  const fs::path d = freshDir("atomic_abort");
  const fs::path p = d / "log.jsonl";
  writeFileAtomically(p, "old\n");
  {
    AtomicFile f(p);
    f.stream() << "new, but never committed\n";
    EXPECT_EQ(readAll(p), "old\n");  // not yet
  }
  EXPECT_EQ(readAll(p), "old\n");
  EXPECT_EQ(filesIn(d), 1u);
  EXPECT_THROW(writeAtomically(p, [](const fs::path&) { throw std::runtime_error("encoder"); }),
               std::runtime_error);
  EXPECT_EQ(readAll(p), "old\n");
  EXPECT_EQ(filesIn(d), 1u);
  fs::remove_all(d);
}

TEST(AtomicFile, AMissingFolderIsAClearError) {
  try {
    writeFileAtomically("/nonexistent-safeflight-dir/x.json", "{}");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-safeflight-dir/x.json"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace sf::server
