#pragma once
// Every event the server streams, numbered: a bounded buffer that publishers
// append to and Server-Sent-Event clients read from by id, so that a client
// that reconnects with Last-Event-ID gets what it missed while the buffer
// still holds it (and is told when it does not).

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

namespace sf::server {

struct StreamedEvent {
  std::int64_t id = 0;
  std::string type;
  std::string data;  ///< the event as JSON text, with "id" and "type"
};

class EventHub {
 public:
  explicit EventHub(std::size_t capacity = 10000);

  /// Appends an event (an object with "type"); sets its "id" and returns it.
  /// The sink (when set) has it before any reader can: a sink that throws
  /// leaves the event unpublished and the exception with the caller.
  std::int64_t publish(nlohmann::json event);

  using Sink = std::function<void(const StreamedEvent&, const nlohmann::json&)>;
  void setSink(Sink sink);
  /// Before serving: the events kept from an earlier run; ids go on after them.
  void restore(std::vector<StreamedEvent> events, std::int64_t last_id);

  struct Batch {
    std::vector<StreamedEvent> events;
    bool gap = false;  ///< events after `after` were dropped from the buffer
    bool closed = false;
  };
  /// Events with id > after (at most max), waiting up to `timeout` for one.
  Batch waitAfter(std::int64_t after, std::chrono::milliseconds timeout, std::size_t max = 256);

  std::int64_t lastId() const;
  /// Wakes every waiter; later waits return at once with closed set.
  void close();

 private:
  const std::size_t capacity_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::deque<StreamedEvent> events_;
  std::int64_t last_id_ = 0;
  bool closed_ = false;
  Sink sink_;
};

}  // namespace sf::server
