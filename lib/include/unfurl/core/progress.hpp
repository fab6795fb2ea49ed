#pragma once
// Progress reporting and cancellation for long operations.

#include <functional>
#include <memory>
#include <string_view>

namespace unfurl {

/// Called with the overall fraction done in [0, 1] and the current stage's name. Return false to
/// cancel: the operation then stops at its next check and throws CancelledError.
using ProgressCallback = std::function<bool(double fraction, std::string_view stage)>;

/// A cheap, copyable handle to a progress callback (or to nothing). Long operations take one,
/// call report() between work units and clean up on cancel (RAII).
///
/// Thread safety: report(), check() and cancelled() may be called from several threads at once;
/// the callback itself is never entered by two threads at the same time.
class Progress {
public:
  /// A progress that reports nowhere and never cancels.
  Progress() = default;
  explicit Progress(ProgressCallback callback);

  /// Reports `fraction` (of this progress's range, clamped to [0, 1]) for `stage`.
  /// \throw CancelledError if the callback returns false (or already did).
  void report(double fraction, std::string_view stage) const;
  /// Throws CancelledError if the operation was cancelled, without calling the callback.
  void check() const;
  /// True once a callback returned false.
  bool cancelled() const noexcept;

  /// A progress covering [begin, end] of this one's range: sub.report(1.0) reports `end` here.
  Progress sub(double begin, double end) const;

private:
  struct State;
  std::shared_ptr<State> m_state;
  double m_begin = 0.0;
  double m_end = 1.0;
};

}  // namespace unfurl
