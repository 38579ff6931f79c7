// SocketCAN on vcan0: two raw CanPorts on the same virtual bus; a SENSOR frame sent by
// one arrives at the other, a VALVE_SETPOINT frame does not (the kernel filter admits only
// the node's IDs 0x101 and 0x701). Exit 77 (ctest SKIP) with the reason when this kernel
// has no AF_CAN or no vcan0 (bring it up: ip link add dev vcan0 type vcan; ip link set up vcan0).
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "pmilc/hw/can_port.hpp"

using namespace pmilc::hw;

int main() {
  std::unique_ptr<CanPort> a, b;
  try {
    a = CanPort::open_socketcan("vcan0");
    b = CanPort::open_socketcan("vcan0");
  } catch (const std::runtime_error& e) {
    std::printf("SKIP: %s\n", e.what());
    return 77;
  }
  Frame setpoint, sample, got;
  if (!encode(ValveSetpoint{3000, true, 1}, setpoint) || !encode(SensorFrame{1234, 0, false, false, false, false, true, 1, 7}, sample))
    return 1;
  if (!a->send(setpoint) || !a->send(sample)) { std::printf("FAIL: send on vcan0\n"); return 1; }
  if (!b->wait_readable(500'000'000) || !b->receive(got, nullptr)) { std::printf("FAIL: nothing received\n"); return 1; }
  if (got.id != kSensorId || got.data != sample.data) {
    std::printf("FAIL: received id 0x%X, expected the SENSOR frame (the filter must drop 0x100)\n", got.id);
    return 1;
  }
  if (b->receive(got, nullptr)) { std::printf("FAIL: a second frame arrived (id 0x%X)\n", got.id); return 1; }
  std::printf("PASS: vcan0 round trip, kernel filter drops 0x100\n");
  return 0;
}
