#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include "pmilc/runtime/spsc_ring.hpp"
#include "test_support/alloc_counter.hpp"

using pmilc::runtime::SpscRing;

TEST(SpscRing, RejectsNonPowerOfTwoCapacity) {
  EXPECT_THROW(SpscRing<int>(0), std::invalid_argument);
  EXPECT_THROW(SpscRing<int>(1), std::invalid_argument);
  EXPECT_THROW(SpscRing<int>(12), std::invalid_argument);
  EXPECT_NO_THROW(SpscRing<int>(16));
}

TEST(SpscRing, FifoOrderFullAndEmpty) {
  SpscRing<int> r(4);
  int v = 0;
  EXPECT_FALSE(r.try_pop(v));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.try_push(i));
  EXPECT_FALSE(r.try_push(99)) << "a full ring of capacity 4 must refuse the 5th element";
  EXPECT_EQ(r.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(r.try_pop(v));
  // Wrap-around: indices go past the capacity many times.
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(r.try_push(i));
    ASSERT_TRUE(r.try_pop(v));
    ASSERT_EQ(v, i);
  }
}

TEST(SpscRing, PushPopAllocateNothing) {
  SpscRing<double> r(1024);
  pmilc::test::AllocationScope scope;
  double v = 0.0;
  std::uint64_t drops = 0;
  for (int i = 0; i < 100000; ++i) {
    if (!r.try_push(i)) ++drops;
    if (i % 3 == 0) (void)r.try_pop(v);  // consumer slower than producer: ring fills, pushes drop
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_GT(drops, 0u);
}

// Two threads: every element the consumer sees arrives in order, none duplicated,
// and pushed + dropped accounts for every attempt. (Also the TSan target.)
TEST(SpscRing, ConcurrentProducerConsumerKeepsOrder) {
  struct Item {
    std::uint64_t seq;
    std::uint64_t check;  // seq·3 + 1: a torn read would break it
  };
  SpscRing<Item> r(256);
  constexpr std::uint64_t kAttempts = 2'000'000;
  std::uint64_t pushed = 0, dropped = 0;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kAttempts; ++i) {
      if (r.try_push(Item{i, i * 3 + 1})) ++pushed; else ++dropped;
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t received = 0, last = 0, bad = 0;
  bool first = true;
  Item it{};
  for (;;) {
    if (r.try_pop(it)) {
      if (it.check != it.seq * 3 + 1 || (!first && it.seq <= last)) ++bad;
      last = it.seq;
      first = false;
      ++received;
    } else if (done.load(std::memory_order_acquire)) {
      break;  // the rest (if any) is drained after join
    }
  }
  producer.join();
  while (r.try_pop(it)) ++received;
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(pushed + dropped, kAttempts);
  EXPECT_EQ(received, pushed);
}
