#pragma once
// A progress bar on stderr for long benchmark runs. On a terminal it redraws in
// place; otherwise it prints a line every 10 %.

#include <unistd.h>

#include <cstdio>
#include <string>

namespace sf::bench {

class ProgressBar {
 public:
  ProgressBar(std::string label, long total)
      : label_(std::move(label)),
        total_(total > 0 ? total : 1),
        tty_(isatty(fileno(stderr)) != 0) {}
  ~ProgressBar() { finish(); }
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(long done) {
    const int pct = static_cast<int>(100 * done / total_);
    if (pct == last_pct_ || (!tty_ && pct / 10 == last_pct_ / 10)) return;
    last_pct_ = pct;
    constexpr int kWidth = 30;
    const int filled = kWidth * pct / 100;
    std::fprintf(stderr, "%s%-24s [%.*s%*s] %3d%%%s", tty_ ? "\r" : "", label_.c_str(), filled,
                 "##############################", kWidth - filled, "", pct, tty_ ? "" : "\n");
    std::fflush(stderr);
  }
  void finish() {
    if (finished_) return;
    finished_ = true;
    update(total_);
    if (tty_) std::fputc('\n', stderr);
  }

 private:
  std::string label_;
  long total_;
  bool tty_;
  int last_pct_ = -1;
  bool finished_ = false;
};

}  // namespace sf::bench
