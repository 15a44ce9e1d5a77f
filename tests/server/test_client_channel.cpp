// engine::ClientChannel, the bounded outbound queue of one WebSocket client: order, the
// wake-up only when the writer is idle, telemetry dropped oldest first with a "lost" notice,
// events never dropped, the binary flag kept, and nothing accepted after close().
#include "server/engine/client_channel.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace amsim::engine {
namespace {

Frame text(const std::string& s) { return std::make_shared<const std::string>(s); }

// Pops until empty; each frame's text.
std::vector<std::string> drain(ClientChannel& channel) {
  std::vector<std::string> out;
  while (auto f = channel.pop()) out.push_back(*f->frame);
  return out;
}

TEST(ClientChannel, FramesComeOutInOrderAndTheCountersFollow) {
  TelemetryCounters counters;
  ClientChannel channel(8, counters, nullptr);
  EXPECT_EQ(counters.clients.load(), 1);
  channel.pushTelemetry(text("t1"));
  channel.pushEvent(text("e1"));
  channel.pushTelemetry(text("t2"));
  EXPECT_EQ(drain(channel), (std::vector<std::string>{"t1", "e1", "t2"}));
  EXPECT_EQ(counters.frames_sent.load(), 2u);
  EXPECT_EQ(counters.events_sent.load(), 1u);
  EXPECT_EQ(counters.frames_dropped.load(), 0u);
  EXPECT_EQ(channel.lost(), 0u);
}

TEST(ClientChannel, TheWriterIsWokenOnlyWhenItIsIdle) {
  TelemetryCounters counters;
  int wakes = 0;
  ClientChannel channel(8, counters, [&] { ++wakes; });
  channel.pushTelemetry(text("a"));
  channel.pushTelemetry(text("b"));  // the writer is already scheduled
  EXPECT_EQ(wakes, 1);
  EXPECT_TRUE(channel.pop());
  EXPECT_TRUE(channel.pop());
  EXPECT_FALSE(channel.pop());  // empty: the writer goes idle
  channel.pushEvent(text("c"));
  EXPECT_EQ(wakes, 2);
}

TEST(ClientChannel, AFullQueueDropsTheOldestTelemetryAndSaysSoBeforeTheNextFrame) {
  TelemetryCounters counters;
  ClientChannel channel(2, counters, nullptr);
  channel.pushEvent(text("e1"));
  channel.pushTelemetry(text("t1"));
  channel.pushTelemetry(text("t2"));
  channel.pushTelemetry(text("t3"));  // drops t1
  channel.pushTelemetry(text("t4"));  // drops t2
  EXPECT_EQ(channel.lost(), 2u);
  EXPECT_EQ(counters.frames_dropped.load(), 2u);
  EXPECT_EQ(drain(channel), (std::vector<std::string>{R"({"type":"lost","lost":2})", "e1", "t3", "t4"}));
  // The notice is sent once per new loss, with the running count.
  channel.pushTelemetry(text("t5"));
  channel.pushTelemetry(text("t6"));
  channel.pushTelemetry(text("t7"));  // drops t5
  EXPECT_EQ(drain(channel), (std::vector<std::string>{R"({"type":"lost","lost":3})", "t6", "t7"}));
}

TEST(ClientChannel, EventsAreNeverDropped) {
  TelemetryCounters counters;
  ClientChannel channel(1, counters, nullptr);
  for (int i = 0; i < 50; ++i) channel.pushEvent(text("e" + std::to_string(i)));
  EXPECT_EQ(drain(channel).size(), 50u);
  EXPECT_EQ(channel.lost(), 0u);
}

TEST(ClientChannel, ACapacityOfZeroStillHoldsOneTelemetryFrame) {
  TelemetryCounters counters;
  ClientChannel channel(0, counters, nullptr);
  channel.pushTelemetry(text("t1"));
  channel.pushTelemetry(text("t2"));
  EXPECT_EQ(drain(channel), (std::vector<std::string>{R"({"type":"lost","lost":1})", "t2"}));
}

TEST(ClientChannel, TheBinaryFlagTravelsWithTheFrame) {
  TelemetryCounters counters;
  ClientChannel channel(4, counters, nullptr);
  channel.pushEvent(text("bin"), true);
  channel.pushTelemetry(text("txt"));
  const auto first = channel.pop();
  const auto second = channel.pop();
  ASSERT_TRUE(first && second);
  EXPECT_TRUE(first->binary);
  EXPECT_FALSE(second->binary);
}

TEST(ClientChannel, AClosedChannelTakesNothingAndForgetsWhatWasQueued) {
  TelemetryCounters counters;
  int wakes = 0;
  ClientChannel channel(4, counters, [&] { ++wakes; });
  channel.pushTelemetry(text("t1"));
  channel.close();
  EXPECT_TRUE(channel.closed());
  channel.pushEvent(text("e1"));
  EXPECT_EQ(wakes, 1);
  EXPECT_FALSE(channel.pop());
}

TEST(ClientChannel, EachChannelHasItsOwnIdAndTheClientCountFollowsItsLife) {
  TelemetryCounters counters;
  {
    ClientChannel a(1, counters, nullptr);
    ClientChannel b(1, counters, nullptr);
    EXPECT_NE(a.id(), b.id());
    EXPECT_EQ(counters.clients.load(), 2);
  }
  EXPECT_EQ(counters.clients.load(), 0);
}

}  // namespace
}  // namespace amsim::engine
