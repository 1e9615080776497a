#include "server/agent/event_hub.hpp"

#include <algorithm>

namespace sf::server {

EventHub::EventHub(std::size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

std::int64_t EventHub::publish(nlohmann::json event) {
  std::int64_t id = 0;
  {
    std::lock_guard lock(m_);
    id = last_id_ + 1;
    event["id"] = id;
    StreamedEvent e;
    e.id = id;
    e.type = event.value("type", "event");
    e.data = event.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    if (sink_) sink_(e, event);
    last_id_ = id;
    events_.push_back(std::move(e));
    while (events_.size() > capacity_) events_.pop_front();
  }
  cv_.notify_all();
  return id;
}

EventHub::Batch EventHub::waitAfter(std::int64_t after, std::chrono::milliseconds timeout,
                                    std::size_t max) {
  std::unique_lock lock(m_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || last_id_ > after; });
  Batch b;
  b.closed = closed_;
  if (events_.empty() || last_id_ <= after) return b;
  const std::int64_t first = events_.front().id;
  b.gap = after + 1 < first;
  const std::size_t start = after + 1 <= first ? 0 : static_cast<std::size_t>(after + 1 - first);
  for (std::size_t i = start; i < events_.size() && b.events.size() < max; ++i)
    b.events.push_back(events_[i]);
  return b;
}

void EventHub::setSink(Sink sink) {
  std::lock_guard lock(m_);
  sink_ = std::move(sink);
}

void EventHub::restore(std::vector<StreamedEvent> events, std::int64_t last_id) {
  std::lock_guard lock(m_);
  events_.clear();
  for (auto& e : events) events_.push_back(std::move(e));
  while (events_.size() > capacity_) events_.pop_front();
  last_id_ = std::max(last_id, events_.empty() ? 0 : events_.back().id);
}

std::int64_t EventHub::lastId() const {
  std::lock_guard lock(m_);
  return last_id_;
}

void EventHub::close() {
  {
    std::lock_guard lock(m_);
    closed_ = true;
  }
  cv_.notify_all();
}

}  // namespace sf::server
