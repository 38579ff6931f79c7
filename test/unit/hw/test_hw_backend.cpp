// HwBackend over a real unix seqpacket CanPort, with the node's end played in-process
// (node_link.hpp): calibration, limits, safe output, every status bit, both sync policies,
// and zero allocations in read()/write(). Expected values are hand computed from the
// calibration formulas (calibration.hpp); tolerances are stated where a double is compared.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <thread>

#include "node_link.hpp"
#include "pmilc/hw/can_port.hpp"
#include "pmilc/hw/hw_backend.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc;
using namespace pmilc::hw;

namespace {

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Frame sensor(std::uint16_t counts, std::uint8_t seq, bool adc_fault = false, bool rejected = false,
             std::uint16_t pressure = 0, bool pvalid = false) {
  SensorFrame s;
  s.position_adc = counts;
  s.pressure_adc = pressure;
  s.pressure_valid = pvalid;
  s.adc_fault = adc_fault;
  s.setpoint_rejected = rejected;
  s.valve_enabled = true;
  s.seq = seq;
  Frame f;
  EXPECT_TRUE(encode(s, f));
  return f;
}

Frame heartbeat(std::uint8_t seq, std::uint8_t state = 2) {
  Frame f;
  EXPECT_TRUE(encode(Heartbeat{state, 1000u * seq, seq}, f));
  return f;
}

// Sample-age limit far above any scheduling delay of a loaded CI machine, for the tests that
// are not about staleness.
HwSettings relaxed() {
  HwSettings s;
  s.max_sample_age_ns = 1'000'000'000;
  return s;
}

class HwBackendTest : public ::testing::Test {
 protected:
  void start(HwSettings s = relaxed()) {
    s.transport.link = "unix:" + node.path();
    auto port = CanPort::open_unix(node.path(), 1.0);
    node.accept();
    ASSERT_TRUE(node.send(sensor(32768, 0)));
    ASSERT_TRUE(node.send(heartbeat(0)));
    be = std::make_unique<HwBackend>(s, std::move(port));
    std::string err;
    ASSERT_TRUE(be->configure(&err)) << err;
    ASSERT_TRUE(be->activate(&err)) << err;
    seq = 1;
  }
  // The newest setpoint the host sent (drains the node side).
  ValveSetpoint last_setpoint() {
    Frame f;
    ValveSetpoint last{};
    bool got = false;
    while (node.receive(f)) {
      Decoded d;
      EXPECT_EQ(decode(f, d), Reject::none);
      EXPECT_EQ(d.kind, MessageKind::valve_setpoint);
      last = d.setpoint;
      got = true;
    }
    EXPECT_TRUE(got);
    return last;
  }
  void settle() { std::this_thread::sleep_for(std::chrono::milliseconds(2)); }  // let the datagram land

  hwtest::NodeLink node;
  std::unique_ptr<HwBackend> be;
  std::uint8_t seq = 0;
};

}  // namespace

TEST(HwCalibration, HandComputedValues) {
  Calibration c;  // defaults: 0–6e5 Pa ↔ 0–10 V, 0.1 m / 65536 counts, zero 32768, 0–10 bar / 65535
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, 1.8e5), 3000);  // 1.8e5/6e5 · 10000 mV
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, 6.0e5), 10000);
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, 7.0e5), 10000);  // clamped to 10 V
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, -1.0), 0);
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, NAN), 0);
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, 30.0), 1);      // 0.5 mV rounds to nearest: 30 Pa = 0.5 mV → 1 (lround)
  EXPECT_EQ(pressure_to_setpoint_mV(c.valve, 29.0), 0);
  EXPECT_DOUBLE_EQ(setpoint_mV_to_pressure(c.valve, 3000), 1.8e5);
  // 655 counts above zero · 0.1/65536 m (an exact binary fraction, so exact equality).
  EXPECT_EQ(counts_to_position_m(c.position, 33423), 655 * (0.1 / 65536.0));
  c.position.direction = -1;
  EXPECT_EQ(counts_to_position_m(c.position, 33423), -655 * (0.1 / 65536.0));
  EXPECT_DOUBLE_EQ(counts_to_pressure_Pa(c.pressure, 65535), 1.0e6);
  EXPECT_TRUE(validate(c).empty());
  c.position.m_per_count = 0.0;
  EXPECT_NE(validate(c), "");
}

TEST_F(HwBackendTest, WriteAppliesLimitsCalibrationAndSafeOutput) {
  start();
  const auto now = mono_ns();
  ASSERT_TRUE(be->write(now, {2.4e5, true}));
  auto sp = last_setpoint();
  EXPECT_EQ(sp.setpoint_mV, 4000);  // 2.4e5 / 6e5 · 10 V
  EXPECT_TRUE(sp.enable);
  const std::uint8_t s0 = sp.seq;
  ASSERT_TRUE(be->write(now, {7.0e5, true}));  // above valve_max 6e5 → clamped
  sp = last_setpoint();
  EXPECT_EQ(sp.setpoint_mV, 10000);
  EXPECT_EQ(sp.seq, static_cast<std::uint8_t>(s0 + 1));  // +1 per frame
  ASSERT_TRUE(be->write(now, {NAN, true}));  // non-finite → safe pressure 1.8e5 = 3000 mV
  EXPECT_EQ(last_setpoint().setpoint_mV, 3000);
  ASSERT_TRUE(be->write(now, {2.4e5, false}));  // cmd.enable = false → safe
  EXPECT_EQ(last_setpoint().setpoint_mV, 3000);
  be->enter_safe_state();  // sends at once …
  sp = last_setpoint();
  EXPECT_EQ(sp.setpoint_mV, 3000);
  EXPECT_TRUE(sp.enable);  // safe_output = hold
  ASSERT_TRUE(be->write(now, {2.4e5, true}));  // … and stays safe until activate()
  EXPECT_EQ(last_setpoint().setpoint_mV, 3000);
  std::string err;
  ASSERT_TRUE(be->deactivate(&err));
  ASSERT_TRUE(be->activate(&err));
  ASSERT_TRUE(be->write(now, {2.4e5, true}));
  EXPECT_EQ(last_setpoint().setpoint_mV, 4000);
  ASSERT_TRUE(be->deactivate(&err));
  EXPECT_EQ(last_setpoint().setpoint_mV, 3000);
  ASSERT_TRUE(be->write(now, {2.4e5, true}));  // inactive → safe
  EXPECT_EQ(last_setpoint().setpoint_mV, 3000);
}

TEST_F(HwBackendTest, SafeOutputDisableSendsEnableZero) {
  HwSettings s = relaxed();
  s.safe_output = SafeOutput::disable;
  start(s);
  be->enter_safe_state();
  EXPECT_FALSE(last_setpoint().enable);
}

TEST_F(HwBackendTest, ReadCalibratesAndReportsAgeAndStaleness) {
  HwSettings s = relaxed();
  s.max_sample_age_ns = 50'000'000;  // 50 ms: above the 2 ms settle even on a loaded machine
  s.calibration.pressure.fitted = true;
  start(s);
  hal::SensorSample out;
  ASSERT_TRUE(be->read(mono_ns(), out));  // the sample that configure() waited for
  EXPECT_EQ(out.position_m, 0.0);         // 32768 counts = zero
  node.send(heartbeat(1));
  ASSERT_TRUE(node.send(sensor(33423, seq++, false, false, 6553, true)));
  settle();
  const auto t = mono_ns();
  ASSERT_TRUE(be->read(t, out));
  EXPECT_EQ(out.position_m, 655 * (0.1 / 65536.0));
  EXPECT_TRUE(out.has_pressure);
  EXPECT_NEAR(out.pressure_Pa, 6553 * (1.0e6 / 65535.0), 1e-6);  // 1 µPa: double rounding only
  EXPECT_EQ(out.status, hal::kSensorOk);
  // The age counts from the kernel receive timestamp: the frame waited the ≥ 2 ms settle in
  // the socket (0.1 ms margin for the realtime→monotonic conversion of the stamp).
  EXPECT_GE(out.age_ns, 1'900'000);
  EXPECT_LT(out.age_ns, 100'000'000);  // generous: a loaded CI machine
  const std::uint64_t seq_before = out.sequence;
  ASSERT_TRUE(be->read(t + 1'000'000, out));  // nothing new
  EXPECT_TRUE(out.status & hal::kSensorStale);
  EXPECT_EQ(out.sequence, seq_before);
  ASSERT_TRUE(be->read(t + 100'000'000, out));  // 100 ms > max_sample_age 50 ms
  EXPECT_TRUE(out.status & hal::kSensorStale);
  EXPECT_GE(out.age_ns, 100'000'000);
  EXPECT_GE(be->counters().reads_too_old, 1u);
}

TEST_F(HwBackendTest, MalformedAndGapAreFlaggedOnceAndNeverReachTheSample) {
  start();
  hal::SensorSample out;
  ASSERT_TRUE(be->read(mono_ns(), out));
  Frame bad = sensor(40000, seq++);
  bad.data[0] ^= 0x01;  // one flipped bit: bad_checksum
  ASSERT_TRUE(node.send(bad));
  const std::uint8_t wire[3] = {1, 2, 3};  // a datagram that is not a struct can_frame
  ASSERT_TRUE(node.send_bytes(wire, sizeof wire));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_TRUE(out.status & hal::kSensorMalformed);
  EXPECT_TRUE(out.status & hal::kSensorStale);  // the bad frame is no new sample
  EXPECT_EQ(out.position_m, 0.0);               // still the last good one
  EXPECT_EQ(be->counters().rejected[static_cast<std::size_t>(Reject::bad_checksum)], 1u);
  EXPECT_EQ(be->counters().link_errors, 1u);
  // seq was consumed by the corrupt frame: the next good frame skips it → a gap: flagged, and the
  // frame is the new sample (it is the newest data).
  ASSERT_TRUE(node.send(sensor(33000, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorSequenceGap);    // Malformed cleared after one report; not stale
  EXPECT_EQ(out.position_m, 232 * (0.1 / 65536.0));  // 33000 − 32768 counts
  EXPECT_EQ(be->counters().sequence_gaps, 1u);
  EXPECT_EQ(be->counters().frames_missed, 1u);
  ASSERT_TRUE(node.send(sensor(33000, static_cast<std::uint8_t>(seq - 1))));  // repeats the SEQ just accepted
  ASSERT_TRUE(node.send(sensor(33001, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorMalformed);  // the repeat; the next frame is accepted
  EXPECT_EQ(out.position_m, 233 * (0.1 / 65536.0));
}

// A duplicated frame is a repeat; of a swapped pair the first (newer) frame is taken as a gap and
// the late one dropped as sequence_old, without resyncing, so the in-order frames after it are
// samples: one swapped pair costs exactly its late frame. The counters and the summary line the
// daemon publishes at stop say so.
TEST_F(HwBackendTest, DuplicatedAndSwappedFramesAreCountedNeverSamples) {
  start();
  hal::SensorSample out;
  ASSERT_TRUE(be->read(mono_ns(), out));
  const std::uint64_t samples0 = be->counters().samples;
  const std::uint8_t s0 = seq;
  const auto at = [s0](int i) { return static_cast<std::uint8_t>(s0 + i); };
  const Frame a = sensor(33000, s0);
  for (const Frame& f : {a, a, sensor(33002, at(2)), sensor(33001, at(1)), sensor(33003, at(3)), sensor(33004, at(4))})
    ASSERT_TRUE(node.send(f));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorMalformed | hal::kSensorSequenceGap);
  EXPECT_EQ(out.position_m, 236 * (0.1 / 65536.0));  // the newest frame (33004 − 32768 counts)
  const HwCounters& c = be->counters();
  EXPECT_EQ(c.samples - samples0, 4u);  // a, s0+2, s0+3, s0+4: only the copy and the late s0+1 are not
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(Reject::sequence_repeat)], 1u);
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(Reject::sequence_old)], 1u);
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(Reject::sequence_gap)], 0u);  // a gap is no rejection
  EXPECT_EQ(c.sequence_gaps, 1u);
  EXPECT_EQ(c.frames_missed, 1u);
  // A late frame alone: dropped, reported as a sequence event (not malformed), the sample unchanged.
  ASSERT_TRUE(node.send(sensor(40000, at(2))));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorSequenceGap | hal::kSensorStale);
  EXPECT_EQ(out.position_m, 236 * (0.1 / 65536.0));
  const std::string line = summary(c);
  EXPECT_EQ(line.rfind("hw link: samples=" + std::to_string(c.samples) + " ", 0), 0u) << line;
  for (const char* want : {" sequence_repeat=1 ", " sequence_gap=1 ", " sequence_old=2 ", " frames_missed=1 ",
                           " sequence_restarts=0 ", " bad_checksum=0 ", " link_errors=0 "})
    EXPECT_NE(line.find(want), std::string::npos) << want << " in " << line;
  EXPECT_EQ(line.find('\n'), std::string::npos);
}

// The node reboots: its SEQ starts again at 0, ≤ kSeqReorderDepth behind the last accepted one (a
// restart further behind is accepted at once: NodeSeqRestartFarBehindIsAcceptedAtOnce). After
// kSeqRestartRun consecutive frames the backend follows it (the run's last frame is the sample), counted once.
TEST_F(HwBackendTest, NodeSeqRestartIsFollowedAfterTheRun) {
  start();
  hal::SensorSample out;
  while (seq != 12) ASSERT_TRUE(node.send(sensor(33000, seq++)));  // last accepted SEQ 11: 0 is 11 behind
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  const std::uint64_t samples0 = be->counters().samples;
  for (std::uint8_t s = 0; s < kSeqRestartRun + 2; ++s) ASSERT_TRUE(node.send(sensor(static_cast<std::uint16_t>(34000 + s), s)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  const HwCounters& c = be->counters();
  EXPECT_EQ(c.rejected[static_cast<std::size_t>(Reject::sequence_old)], kSeqRestartRun - 1u);
  EXPECT_EQ(c.sequence_restarts, 1u);
  EXPECT_EQ(c.samples - samples0, 3u);  // the run's last frame and the two after it
  EXPECT_EQ(out.position_m, (34000 + kSeqRestartRun + 1 - 32768) * (0.1 / 65536.0));
  EXPECT_TRUE(out.status & hal::kSensorSequenceGap);
  EXPECT_TRUE(out.status & hal::kNodeRestart);  // its own trip reason (node-restart)
}

// Issue 19 item 2: a reboot that lands far behind (here 0 after 100) is followed at its first frame,
// flagged kNodeRestart, no sample lost (it used to cost kSeqRestartRun − 1 = 7 frames: sensor-stale
// against a 5 ms window).
TEST_F(HwBackendTest, NodeSeqRestartFarBehindIsAcceptedAtOnce) {
  start();
  hal::SensorSample out;
  while (seq != 101) ASSERT_TRUE(node.send(sensor(33000, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  ASSERT_TRUE(be->read(mono_ns(), out));  // 100 frames: two reads of max_frames_per_read = 64
  const std::uint64_t samples0 = be->counters().samples;
  ASSERT_TRUE(node.send(sensor(34000, 0)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(be->counters().samples - samples0, 1u);
  EXPECT_EQ(be->counters().sequence_restarts, 1u);
  EXPECT_EQ(be->counters().rejected[static_cast<std::size_t>(Reject::sequence_old)], 0u);
  EXPECT_TRUE(out.status & hal::kNodeRestart);
}

// A host restart against a running node: the first setpoint continues the node's SETPOINT_SEQ_ECHO
// (its last accepted SEQ), so the node's tracker sees it in order, not 1..127 behind (sequence_old).
TEST(HwBackendSeq, FirstSetpointContinuesTheNodesEcho) {
  hwtest::NodeLink node;
  HwSettings s = relaxed();
  s.transport.link = "unix:" + node.path();
  auto port = CanPort::open_unix(node.path(), 1.0);
  node.accept();
  SensorFrame sf;
  sf.position_adc = 32768;
  sf.setpoint_seq_echo = 100;
  Frame f;
  ASSERT_TRUE(encode(sf, f));
  ASSERT_TRUE(node.send(f));
  HwBackend be(s, std::move(port));
  std::string err;
  ASSERT_TRUE(be.configure(&err)) << err;
  ASSERT_TRUE(node.receive(f));
  Decoded d;
  ASSERT_EQ(decode(f, d), Reject::none);
  EXPECT_EQ(d.kind, MessageKind::valve_setpoint);
  EXPECT_EQ(d.seq, 101);  // the safe setpoint configure() sends
  EXPECT_EQ(be.counters().last_setpoint_seq, 101);
}

TEST_F(HwBackendTest, NodeFlagsMapToStatusBits) {
  start();
  hal::SensorSample out;
  ASSERT_TRUE(node.send(sensor(32768, seq++, /*adc_fault=*/true)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kNodeFault);
  ASSERT_TRUE(node.send(sensor(32768, seq++, false, /*rejected=*/true)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kValveRejected);
  ASSERT_TRUE(node.send(sensor(0, seq++)));  // below a calibrated adc_min? default adc_min = 0: in range
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorOk);
  ASSERT_TRUE(node.send(heartbeat(1, 3)));  // NODE_STATE = FAULT
  ASSERT_TRUE(node.send(sensor(0, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kNodeFault);
  node.hang_up();  // the link going down is a node fault too
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_TRUE(out.status & hal::kNodeFault);
}

TEST_F(HwBackendTest, OutOfRangeCounts) {
  HwSettings s = relaxed();
  s.calibration.position.adc_min = 1000;
  s.calibration.position.adc_max = 64000;
  start(s);
  hal::SensorSample out;
  ASSERT_TRUE(node.send(sensor(999, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorOutOfRange);
  ASSERT_TRUE(node.send(sensor(1000, seq++)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_EQ(out.status, hal::kSensorOk);
}

TEST_F(HwBackendTest, HeartbeatLostAfterTimeout) {
  HwSettings s = relaxed();
  s.heartbeat_timeout_ns = 50'000'000;  // 50 ms
  s.max_sample_age_ns = 1'000'000'000;
  start(s);
  hal::SensorSample out;
  const auto t0 = mono_ns();  // the last heartbeat arrived before this
  ASSERT_TRUE(node.send(sensor(32768, seq++)));
  settle();
  ASSERT_TRUE(be->read(t0 + 10'000'000, out));
  EXPECT_FALSE(out.status & hal::kSensorHeartbeatLost);
  ASSERT_TRUE(be->read(t0 + 60'000'000, out));  // > 50 ms after the last heartbeat
  EXPECT_TRUE(out.status & hal::kSensorHeartbeatLost);
  ASSERT_TRUE(node.send(heartbeat(1)));
  settle();
  ASSERT_TRUE(be->read(mono_ns(), out));
  EXPECT_FALSE(out.status & hal::kSensorHeartbeatLost);
}

TEST_F(HwBackendTest, WaitPolicyBlocksUntilAFreshSampleOrTheTimeout) {
  HwSettings s = relaxed();
  s.sync = SyncPolicy::wait;
  s.wait_timeout_ns = 20'000'000;  // 20 ms
  start(s);
  hal::SensorSample out;
  ASSERT_TRUE(be->read(mono_ns(), out));
  // No sample comes: read returns after ≈ the timeout, stale-flagged.
  auto t = mono_ns();
  ASSERT_TRUE(be->read(t, out));
  const auto waited = mono_ns() - t;
  EXPECT_TRUE(out.status & hal::kSensorStale);
  EXPECT_GE(waited, 19'000'000);  // ppoll may return up to its timer slack early? no: never early by > 1 ms
  EXPECT_LT(waited, 200'000'000); // generous upper bound for a loaded 2-core CI machine
  EXPECT_EQ(be->counters().wait_timeouts, 1u);
  // A sample sent 5 ms into the wait ends it: the backend's own timeout counter says which ended the wait.
  // (The old "< 19 ms after the read began" measured the host's scheduling of the sender: under stress-ng it sent
  // 15 ms late and the read returned at 20.4 ms.) When the host ran the sender past the wait's 20 ms timeout,
  // that attempt cannot judge the wait: up to three attempts.
  bool judged = false;
  for (int attempt = 0; attempt < 3 && !judged; ++attempt) {
    std::atomic<std::int64_t> sent_ns{0};
    const std::uint8_t this_seq = seq++;
    const auto timeouts_before = be->counters().wait_timeouts;
    std::thread sender([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      sent_ns.store(mono_ns());
      node.send(sensor(33423, this_seq));
    });
    t = mono_ns();
    ASSERT_TRUE(be->read(t, out));
    const auto returned = mono_ns();
    sender.join();
    const bool timed_out = be->counters().wait_timeouts != timeouts_before;
    if (timed_out && sent_ns.load() - t >= 19'000'000) {  // the host ran the sender after the timeout
      settle();
      ASSERT_TRUE(be->read(mono_ns(), out));  // take the late sample out of the link before the next attempt
      continue;
    }
    judged = true;
    EXPECT_FALSE(timed_out) << "the 20 ms timeout, not the sample sent " << (sent_ns.load() - t) / 1000
                            << " µs into the wait, ended it";
    EXPECT_FALSE(out.status & hal::kSensorStale);
    EXPECT_EQ(out.position_m, 655 * (0.1 / 65536.0));
    EXPECT_GE(returned - t, 4'000'000);   // it waited for the sample (the sender slept 5 ms)
    EXPECT_GE(returned, sent_ns.load());  // and returned only after it was sent
  }
  EXPECT_TRUE(judged) << "the sender ran past the wait's timeout in all three attempts: the host, not the wait";
}

TEST_F(HwBackendTest, ReadWriteAllocateNothingOver100kTicks) {
  HwSettings s = relaxed();
  s.max_sample_age_ns = 1'000'000'000;
  start(s);
  hal::SensorSample out;
  Frame f;
  std::uint64_t sent = 0, received = 0, bad_status = 0;
  while (node.receive(f)) {
  }  // the safe setpoint configure() sent
  const pmilc::test::AllocationScope scope;
  for (int k = 0; k < 100'000; ++k) {
    if (node.send(sensor(static_cast<std::uint16_t>(32768 + (k % 1000)), seq++))) ++sent;
    if (k % 100 == 0) node.send(heartbeat(static_cast<std::uint8_t>(k / 100 + 1)));
    const auto now = mono_ns();
    if (!be->read(now, out)) ++bad_status;
    if (out.status & (hal::kSensorMalformed | hal::kSensorSequenceGap)) ++bad_status;
    be->write(now, {1.8e5 + 1e3 * (k % 7), true});
    while (node.receive(f)) ++received;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(sent, 100'000u);
  EXPECT_EQ(received, 100'000u);
  EXPECT_EQ(bad_status, 0u);
  EXPECT_EQ(be->counters().samples, 100'001u);  // + the one configure() waited for
}
