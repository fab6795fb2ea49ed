#include "unfurl/core/progress.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "unfurl/core/error.hpp"

using namespace unfurl;

TEST(Progress, DefaultReportsNowhereAndNeverCancels) {
  const Progress progress;
  EXPECT_NO_THROW(progress.report(0.5, "x"));
  EXPECT_NO_THROW(progress.check());
  EXPECT_FALSE(progress.cancelled());
}

TEST(Progress, SubRangesMapIntoTheParentRange) {
  std::vector<double> seen;
  const Progress progress([&](double f, std::string_view) {
    seen.push_back(f);
    return true;
  });
  const Progress half = progress.sub(0.5, 1.0);
  half.report(0.0, "a");
  half.report(0.5, "a");
  half.sub(0.0, 0.5).report(1.0, "b");
  progress.report(2.0, "clamped");
  ASSERT_EQ(seen.size(), 4u);
  EXPECT_DOUBLE_EQ(seen[0], 0.5);
  EXPECT_DOUBLE_EQ(seen[1], 0.75);
  EXPECT_DOUBLE_EQ(seen[2], 0.75);
  EXPECT_DOUBLE_EQ(seen[3], 1.0);
}

TEST(Progress, CallbackReturningFalseCancelsEveryCopy) {
  std::string lastStage;
  const Progress progress([&](double f, std::string_view stage) {
    lastStage = stage;
    return f < 0.5;
  });
  const Progress copy = progress.sub(0.0, 1.0);
  EXPECT_NO_THROW(progress.report(0.25, "early"));
  EXPECT_THROW(copy.report(0.75, "late"), CancelledError);
  EXPECT_EQ(lastStage, "late");
  EXPECT_TRUE(progress.cancelled());
  EXPECT_THROW(progress.check(), CancelledError);
}

TEST(Progress, ReportIsSafeFromSeveralThreads) {
  int calls = 0;  // not atomic on purpose: the callback is serialized
  const Progress progress([&](double, std::string_view) {
    ++calls;
    return true;
  });
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 1000; ++i) progress.report(i / 1000.0, "work");
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(calls, 4000);
}

// A thread that waits for the callback while another one cancels must not call it again: after a
// cancel the callback is never entered (what the cancel-at-any-report tests rely on).
TEST(Progress, NoCallbackAfterACancelFromAnotherThread) {
  std::atomic<int> calls{0};
  std::atomic<bool> firstEntered{false};
  const Progress progress([&](double, std::string_view) {
    if (++calls == 1) {
      firstEntered = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the other thread queues up
      return false;
    }
    return true;
  });
  std::thread canceller([&] { EXPECT_THROW(progress.report(0.1, "a"), CancelledError); });
  while (!firstEntered) std::this_thread::yield();
  std::thread waiter([&] { EXPECT_THROW(progress.report(0.2, "b"), CancelledError); });
  canceller.join();
  waiter.join();
  EXPECT_EQ(calls.load(), 1);
}
