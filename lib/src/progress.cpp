#include "unfurl/core/progress.hpp"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl {

struct Progress::State {
  ProgressCallback callback;
  std::mutex mutex;  // serializes callback calls
  std::atomic<bool> cancelled{false};
};

Progress::Progress(ProgressCallback callback) {
  if (callback) {
    m_state = std::make_shared<State>();
    m_state->callback = std::move(callback);
  }
}

void Progress::report(double fraction, std::string_view stage) const {
  if (!m_state) return;
  check();
  const double f = m_begin + (m_end - m_begin) * std::clamp(fraction, 0.0, 1.0);
  bool keepGoing = true;
  {
    std::lock_guard lock(m_state->mutex);
    check();  // another thread may have cancelled while this one waited: no call after a cancel
    keepGoing = m_state->callback(f, stage);
    if (!keepGoing) m_state->cancelled = true;  // under the lock: a waiting thread sees it
  }
  if (!keepGoing) check();
}

void Progress::check() const {
  if (m_state && m_state->cancelled.load(std::memory_order_relaxed)) {
    throw CancelledError("cancelled");
  }
}

bool Progress::cancelled() const noexcept { return m_state && m_state->cancelled.load(); }

Progress Progress::sub(double begin, double end) const {
  Progress child = *this;
  child.m_begin = m_begin + (m_end - m_begin) * std::clamp(begin, 0.0, 1.0);
  child.m_end = m_begin + (m_end - m_begin) * std::clamp(end, 0.0, 1.0);
  return child;
}

}  // namespace unfurl
