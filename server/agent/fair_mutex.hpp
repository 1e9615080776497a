#pragma once
// A mutex that is handed over in the order it was asked for (a ticket lock).
//
// The agent's lock is taken by the flight loop every period and by every HTTP
// request. std::mutex makes no promise of order: a loop that has fallen behind
// (a slow or instrumented build) unlocks and locks again at once, usually before
// a woken waiter runs, and the requests starve for as long as it stays behind.
// With tickets, each waiter is served after at most the holders ahead of it.

#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace sf::server {

class FairMutex {
 public:
  FairMutex() = default;
  FairMutex(const FairMutex&) = delete;
  FairMutex& operator=(const FairMutex&) = delete;

  void lock() {
    std::unique_lock lk(m_);
    const std::uint64_t ticket = next_ticket_++;
    turn_.wait(lk, [&] { return now_serving_ == ticket; });
  }

  bool try_lock() {
    std::lock_guard lk(m_);
    if (now_serving_ != next_ticket_) return false;
    ++next_ticket_;
    return true;
  }

  /// How many are waiting for their turn (diagnostics and tests).
  std::uint64_t waiting() const {
    std::lock_guard lk(m_);
    return next_ticket_ - now_serving_ - (next_ticket_ > now_serving_ ? 1 : 0);
  }

  void unlock() {
    {
      std::lock_guard lk(m_);
      ++now_serving_;
    }
    turn_.notify_all();
  }

 private:
  mutable std::mutex m_;
  std::condition_variable turn_;
  std::uint64_t next_ticket_ = 0;  ///< the ticket the next caller draws
  std::uint64_t now_serving_ = 0;  ///< the ticket that holds the lock
};

}  // namespace sf::server
