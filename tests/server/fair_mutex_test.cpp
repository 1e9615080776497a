// The agent's lock hands over in the order it was asked for, so a flight loop
// that unlocks and locks again at once cannot starve the requests.

#include "server/agent/fair_mutex.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sf::server {
namespace {

bool waitUntil(const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

TEST(FairMutex, WaitersAreServedInTheOrderTheyAskedBeforeTheHolderAgain) {
  FairMutex m;
  std::mutex order_m;
  std::vector<char> order;
  auto record = [&](char who) {
    std::lock_guard lk(order_m);
    order.push_back(who);
  };
  m.lock();  // the flight loop, ticking
  EXPECT_EQ(m.waiting(), 0u);
  std::thread b([&] {
    std::lock_guard lk(m);
    record('b');
  });
  ASSERT_TRUE(waitUntil([&] { return m.waiting() == 1; }));
  std::thread c([&] {
    std::lock_guard lk(m);
    record('c');
  });
  ASSERT_TRUE(waitUntil([&] { return m.waiting() == 2; }));
  // The loop lets go and at once asks again, as a loop behind schedule does:
  // both requests go first.
  m.unlock();
  m.lock();
  record('a');
  m.unlock();
  b.join();
  c.join();
  EXPECT_EQ(order, (std::vector<char>{'b', 'c', 'a'}));
  EXPECT_EQ(m.waiting(), 0u);
}

TEST(FairMutex, TryLockTakesOnlyAFreeLock) {
  FairMutex m;
  ASSERT_TRUE(m.try_lock());
  std::thread other([&] { EXPECT_FALSE(m.try_lock()); });
  other.join();
  m.unlock();
  std::thread again([&] {
    EXPECT_TRUE(m.try_lock());
    m.unlock();
  });
  again.join();
}

TEST(FairMutex, ManyThreadsCountingUnderItLoseNothing) {
  FairMutex m;
  long count = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      for (int i = 0; i < 5000; ++i) {
        std::lock_guard lk(m);
        ++count;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(count, 20000);
}

}  // namespace
}  // namespace sf::server
