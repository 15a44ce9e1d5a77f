// sys::WakeBatch alone: no batch, no hold; one delivery per loop however many wakes; a
// full table delivers at once; nested batches; release() ends it early.
#include "server/sys/wake_batch.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace amsim::sys {
namespace {

struct Loop {
  int woken = 0;
  static void deliver(void* loop) { ++static_cast<Loop*>(loop)->woken; }
  // What a loop's wake path does: held, or woken now.
  void wake() {
    if (!WakeBatch::hold(this, &Loop::deliver)) deliver(this);
  }
};

TEST(WakeBatch, WithoutABatchEveryWakeIsDeliveredAtOnce) {
  Loop loop;
  EXPECT_FALSE(WakeBatch::open());
  loop.wake();
  loop.wake();
  EXPECT_EQ(loop.woken, 2);
}

TEST(WakeBatch, ALoopWokenManyTimesInABatchIsWokenOnceAtItsEnd) {
  Loop a, b;
  {
    WakeBatch batch;
    EXPECT_TRUE(WakeBatch::open());
    for (int i = 0; i < 50; ++i) {
      a.wake();
      b.wake();
    }
    EXPECT_EQ(a.woken, 0);
    EXPECT_EQ(b.woken, 0);
  }
  EXPECT_EQ(a.woken, 1);
  EXPECT_EQ(b.woken, 1);
  EXPECT_FALSE(WakeBatch::open());
}

TEST(WakeBatch, ReleaseDeliversNowAndTheBatchIsClosed) {
  Loop a;
  WakeBatch batch;
  a.wake();
  batch.release();
  EXPECT_EQ(a.woken, 1);
  EXPECT_FALSE(WakeBatch::open());
  a.wake();  // no batch any more: at once
  EXPECT_EQ(a.woken, 2);
}

TEST(WakeBatch, BeyondItsTableAWakeIsDeliveredAtOnceAndNoneIsLost) {
  std::vector<Loop> loops(40);
  {
    WakeBatch batch;
    for (auto& l : loops) l.wake();
    int now = 0;
    for (auto& l : loops) now += l.woken;
    EXPECT_GT(now, 0);  // the table is smaller than 40
    EXPECT_LT(now, 40);
  }
  for (auto& l : loops) EXPECT_EQ(l.woken, 1);
}

TEST(WakeBatch, AnInnerBatchDeliversItsOwnAndTheOuterOneResumes) {
  Loop a, b;
  {
    WakeBatch outer;
    a.wake();
    {
      WakeBatch inner;
      b.wake();
    }
    EXPECT_EQ(b.woken, 1);
    EXPECT_EQ(a.woken, 0);
    EXPECT_TRUE(WakeBatch::open());
  }
  EXPECT_EQ(a.woken, 1);
}

TEST(WakeBatch, ABatchBelongsToItsThread) {
  Loop a;
  WakeBatch batch;
  std::thread other([&] { a.wake(); });  // no batch on that thread: at once
  other.join();
  EXPECT_EQ(a.woken, 1);
}

}  // namespace
}  // namespace amsim::sys
