// Tests of PoolSharing, the decision between a pool's threads and its caller alone, on a
// simulated clock: a pool that gets its cores stays on them, one that gets no more than a core
// goes alone after a trial that it wins, tries its threads again later, and a trial that loses
// is undone and not repeated for a while.
#include "amppi/core/pool_sharing.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>

namespace amppi {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// Calls of 1 ms wall time each at `rate` (work = rate x wall), on a clock it advances.
struct Calls {
  PoolSharing& sharing;
  std::int64_t now = 0;
  // Runs `n` calls; how many of them were run alone (alone() before each).
  int run(int n, double rate) {
    int alone = 0;
    for (int i = 0; i < n; ++i) {
      if (sharing.alone()) ++alone;
      now += kMs;
      sharing.count(static_cast<std::int64_t>(rate * kMs), kMs, now);
    }
    return alone;
  }
};

TEST(PoolSharing, APoolThatGetsItsCoresNeverGoesAlone) {
  PoolSharing sharing;
  Calls calls{sharing};
  EXPECT_EQ(calls.run(20'000, 1.9), 0);  // 20 s of calls
  EXPECT_FALSE(sharing.alone());
  EXPECT_DOUBLE_EQ(sharing.pool_rate(), 1.9);
}

TEST(PoolSharing, APoolThatGetsOneCoresWorthGoesAloneAndTriesItsThreadsAgain) {
  PoolSharing sharing;  // windows of 0.1 s, 0.15 s to settle, trials of the threads every 2 s
  Calls calls{sharing};
  calls.run(100, 0.6);  // one window on the pool: a trial alone
  EXPECT_TRUE(sharing.alone());
  EXPECT_TRUE(sharing.trial());
  calls.run(149, 0.1);  // settling (the 0.15 s after the switch): left out, however slow
  EXPECT_TRUE(sharing.trial());
  calls.run(100, 0.9);  // the trial's window: better than the pool's 0.6
  EXPECT_TRUE(sharing.alone());
  EXPECT_FALSE(sharing.trial());
  EXPECT_DOUBLE_EQ(sharing.alone_rate(), 0.9);
  // Alone until 2 s after the switch, then a trial of the threads, which lose (0.5 < 0.9).
  calls.run(1'700, 0.9);
  EXPECT_TRUE(sharing.alone());
  calls.run(100, 0.9);
  EXPECT_FALSE(sharing.alone());
  EXPECT_TRUE(sharing.trial());
  calls.run(250, 0.5);  // settle, then the window
  EXPECT_TRUE(sharing.alone());
  // The next trial of the threads wins: the other process is gone.
  calls.run(2'100, 0.9);
  EXPECT_FALSE(sharing.alone());
  calls.run(250, 1.9);
  EXPECT_FALSE(sharing.alone());
  EXPECT_FALSE(sharing.trial());
  EXPECT_EQ(calls.run(10'000, 1.9), 0);
}

TEST(PoolSharing, ATrialAloneThatLosesIsUndoneAndNotRepeatedForAWhile) {
  PoolSharing sharing;
  Calls calls{sharing};
  calls.run(100, 1.1);  // below 1.25: a trial alone
  ASSERT_TRUE(sharing.alone());
  calls.run(250, 1.0);  // alone did less than the pool's 1.1
  EXPECT_FALSE(sharing.alone());
  // No trial for 2 s however the pool does, then one.
  EXPECT_EQ(calls.run(1'900, 1.1), 0);
  calls.run(200, 1.1);
  EXPECT_TRUE(sharing.alone());
}

TEST(PoolSharing, AWindowNeedsItsCallsAndItsTime) {
  PoolSharing sharing;
  Calls calls{sharing};
  calls.run(99, 0.5);  // 99 ms: no window yet
  EXPECT_FALSE(sharing.alone());
  calls.run(1, 0.5);
  EXPECT_TRUE(sharing.alone());
  // Calls far apart: 7 calls over 0.7 s make no window (8 calls at least).
  PoolSharing sparse;
  std::int64_t now = 0;
  for (int i = 0; i < 7; ++i) {
    now += 100 * kMs;
    sparse.count(kMs / 2, kMs, now);
  }
  EXPECT_FALSE(sparse.alone());
  sparse.count(kMs / 2, kMs, now + 100 * kMs);
  EXPECT_TRUE(sparse.alone());
}

TEST(PoolSharing, ZeroTryAloneBelowNeverGoesAlone) {
  PoolSharing::Settings settings;
  settings.try_alone_below = 0.0;
  PoolSharing sharing(settings);
  Calls calls{sharing};
  EXPECT_EQ(calls.run(10'000, 0.1), 0);
}

TEST(PoolSharing, RejectsBadSettings) {
  const auto with = [](auto change) {
    PoolSharing::Settings s;
    change(s);
    return s;
  };
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.window_calls = 0; })), std::invalid_argument);
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.window_ns = -1; })), std::invalid_argument);
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.settle_ns = -1; })), std::invalid_argument);
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.alone_ns = -1; })), std::invalid_argument);
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.try_alone_below = -0.5; })),
               std::invalid_argument);
  EXPECT_THROW(PoolSharing(with([](auto& s) { s.try_alone_below = 0.0 / 0.0; })),
               std::invalid_argument);
}

}  // namespace
}  // namespace amppi
