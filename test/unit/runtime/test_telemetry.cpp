#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "pmilc/telemetry/convert.hpp"
#include "pmilc/telemetry/publisher.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::telemetry;
using pmilc::runtime::TickRecord;

namespace {
TickRecord record(std::int32_t k) {
  TickRecord r;
  r.utime_us = 1000 + k;
  r.trial = 3;
  r.k = k;
  r.x_r1 = 0.01 * k;
  r.z1 = -1e-4 * k;
  r.u = 250.5 * k;
  r.theta_hat[0] = -5000.0;
  r.theta_hat[1] = -800.0 + k;
  r.valve_pressure_Pa = 1.8e5 + k;
  r.supervisor_state = 0;
  r.lateness_ns = 12345 + k;
  r.sample_sequence = (std::int64_t{1} << 40) + k;  // beyond 32 bits: the int64 survives
  r.sample_periods = 1 + k % 3;
  return r;
}
PublisherConfig memq(std::uint32_t decimation = 1, std::size_t capacity = 1024) {
  PublisherConfig c;
  c.url = "memq://";
  c.decimation = decimation;
  c.ring_capacity = capacity;
  return c;
}
struct StateSink {
  std::vector<pmilc_lcm::pmilc_state_t> got;
  void on(const lcm::ReceiveBuffer*, const std::string&, const pmilc_lcm::pmilc_state_t* m) { got.push_back(*m); }
};
void pump(lcm::LCM& l) {
  while (l.handleTimeout(0) > 0) {
  }
}
}  // namespace

TEST(Telemetry, PublishSubscribeDecodeRoundTrip) {
  Publisher pub(memq());
  StateSink sink;
  pub.lcm().subscribe("PMILC_STATE", &StateSink::on, &sink);
  for (std::int32_t k = 0; k < 5; ++k) ASSERT_TRUE(pub.offer(record(k)));
  EXPECT_EQ(pub.drain(), 5u);
  pump(pub.lcm());
  ASSERT_EQ(sink.got.size(), 5u);
  for (std::int32_t k = 0; k < 5; ++k) {
    const TickRecord back = from_lcm(sink.got[static_cast<std::size_t>(k)]);
    const TickRecord want = record(k);
    EXPECT_EQ(back.k, want.k);
    EXPECT_EQ(back.utime_us, want.utime_us);
    EXPECT_EQ(back.u, want.u);  // doubles travel bit-exact through LCM encoding
    EXPECT_EQ(back.theta_hat[1], want.theta_hat[1]);
    EXPECT_EQ(back.valve_pressure_Pa, want.valve_pressure_Pa);
    EXPECT_EQ(back.lateness_ns, want.lateness_ns);
    EXPECT_EQ(back.sample_sequence, want.sample_sequence);  // pmilc-replay --verify's estimator inputs
    EXPECT_EQ(back.sample_periods, want.sample_periods);
  }
}

TEST(Telemetry, DecimationKeepsEveryNth) {
  Publisher pub(memq(3));
  StateSink sink;
  pub.lcm().subscribe("PMILC_STATE", &StateSink::on, &sink);
  for (std::int32_t k = 0; k < 10; ++k) pub.offer(record(k));
  pub.drain();
  pump(pub.lcm());
  ASSERT_EQ(sink.got.size(), 4u);  // k = 0, 3, 6, 9
  EXPECT_EQ(sink.got[3].k, 9);
}

TEST(Telemetry, FullRingDropsAndCounts) {
  Publisher pub(memq(1, 4));
  int ok = 0;
  for (std::int32_t k = 0; k < 10; ++k) ok += pub.offer(record(k)) ? 1 : 0;
  EXPECT_EQ(ok, 4);
  EXPECT_EQ(pub.drops(), 6u);
  EXPECT_EQ(pub.drain(), 4u);
}

TEST(Telemetry, OfferAllocatesNothing) {
  Publisher pub(memq(2, 256));
  std::uint64_t allocs = 0;
  for (int batch = 0; batch < 100; ++batch) {
    pmilc::test::AllocationScope scope;
    for (std::int32_t k = 0; k < 1000; ++k) (void)pub.offer(record(k));  // includes full-ring drops
    allocs += scope.allocations();
    pub.drain();  // the non-RT side may allocate (LCM encoding): outside the scope
    pump(pub.lcm());
  }
  EXPECT_EQ(allocs, 0u) << "over 100 000 offer() calls";
  EXPECT_GT(pub.drops(), 0u);
}

TEST(Telemetry, BackgroundThreadPublishesEverything) {
  Publisher pub(memq(1, 4096));
  StateSink sink;
  pub.lcm().subscribe("PMILC_STATE", &StateSink::on, &sink);
  pub.start();
  for (std::int32_t k = 0; k < 2000; ++k) {
    ASSERT_TRUE(pub.offer(record(k)));
    if (k % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  pub.stop();
  pump(pub.lcm());
  EXPECT_EQ(pub.drops(), 0u);
  ASSERT_EQ(sink.got.size(), 2000u);
  for (std::size_t i = 0; i < sink.got.size(); ++i) ASSERT_EQ(sink.got[i].k, static_cast<std::int32_t>(i));
}

TEST(Telemetry, TrialEventBuffersRoundTrip) {
  Publisher pub(PublisherConfig{"memq://", "RIG1_", 1, 16, 1'000'000});
  pmilc_lcm::pmilc_trial_t trial_got{};
  pmilc_lcm::pmilc_event_t event_got{};
  pmilc_lcm::pmilc_buffers_t buf_got{};
  lcm::LCM& l = pub.lcm();
  l.subscribe<pmilc_lcm::pmilc_trial_t>("RIG1_TRIAL", [&](const lcm::ReceiveBuffer*, const std::string&, const pmilc_lcm::pmilc_trial_t* m) { trial_got = *m; });
  l.subscribe<pmilc_lcm::pmilc_event_t>("RIG1_EVENT", [&](const lcm::ReceiveBuffer*, const std::string&, const pmilc_lcm::pmilc_event_t* m) { event_got = *m; });
  l.subscribe<pmilc_lcm::pmilc_buffers_t>("RIG1_BUFFERS", [&](const lcm::ReceiveBuffer*, const std::string&, const pmilc_lcm::pmilc_buffers_t* m) { buf_got = *m; });

  pmilc_lcm::pmilc_trial_t t{};
  t.trial = 7;
  t.max_abs_z1 = 0.0031;
  t.lateness_p99_ns = 55'000;
  pub.publish_trial(t);

  std::vector<TickRecord> hist;
  for (std::int32_t k = 0; k < 300; ++k) hist.push_back(record(k));
  pub.publish_event(make_event(99, 7, 299, pmilc_lcm::pmilc_event_t::SEVERITY_TRIP,
                               pmilc_lcm::pmilc_event_t::REASON_POSITION_LIMIT, "position limit: |x1| 0.0481 m", hist.data(), hist.size()));

  pmilc_lcm::pmilc_buffers_t b{};
  b.trial = 8;
  b.n = 3;
  b.c = 2;
  b.channel_names = {"u_ilc", "theta_hat_1"};
  b.data = {{1.0, 2.0, 3.0}, {4.0, 5.0, 6.0}};
  b.controller_kind = "rcilc";
  pub.publish_buffers(b);
  pump(l);

  EXPECT_EQ(trial_got.trial, 7);
  EXPECT_EQ(trial_got.max_abs_z1, 0.0031);
  EXPECT_EQ(trial_got.lateness_p99_ns, 55'000);
  EXPECT_EQ(event_got.n_states, 300);
  ASSERT_EQ(event_got.states.size(), 300u);
  EXPECT_EQ(event_got.states[299].k, 299);
  EXPECT_EQ(event_got.reason, 1);
  EXPECT_EQ(event_got.text, "position limit: |x1| 0.0481 m");
  ASSERT_EQ(buf_got.data.size(), 2u);
  EXPECT_EQ(buf_got.data[1][2], 6.0);
  EXPECT_EQ(buf_got.channel_names[1], "theta_hat_1");
}

TEST(Telemetry, BadConfigIsOneLineError) {
  PublisherConfig c = memq();
  c.decimation = 0;
  EXPECT_THROW(Publisher{c}, std::invalid_argument);
  c = memq();
  c.url = "nosuchprovider://x";
  try {
    Publisher p(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "telemetry: cannot open LCM URL nosuchprovider://x");
  }
}
