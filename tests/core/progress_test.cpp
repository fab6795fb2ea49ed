#include "unfurl/core/progress.hpp"

#include <gtest/gtest.h>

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
