// Fuzz target: the daemon's config loader (src/daemon/daemon_config.cpp) on arbitrary text,
// i.e. what load_daemon_config does after reading the file: the scenario sections plus
// [backend] [backend.hw] [supervisor] [telemetry] [persistence] [realtime] [daemon] [commands],
// then finish() (unknown keys), then the hw-backend combination check.
// The only acceptable failure is pmilc::config::ConfigError with a one-line message starting
// "config error: "; any other exception escapes and libFuzzer reports it as a crash.
// Properties of an accepted config: its [backend.hw] settings validate, the hw safe pressure is
// the supervisor's (never two "safe" valves), and hw_backend_problem is empty or one line.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "pmilc/config/reader.hpp"
#include "pmilc/daemon/daemon_config.hpp"
#include "pmilc/hw/hw_settings.hpp"

namespace {
bool one_line(std::string_view m) { return m.find('\n') == std::string_view::npos; }
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const pmilc::config::Document doc = pmilc::config::Document::parse(text, "fuzz.toml");
    const pmilc::daemon::DaemonConfig c = pmilc::daemon::read_daemon_config(doc);
    if (!pmilc::hw::validate(c.hw).empty()) std::abort();
    if (c.hw.safe_pressure_Pa != c.supervisor.safe_pressure_Pa) std::abort();
    if (!one_line(pmilc::daemon::hw_backend_problem(c))) std::abort();
    (void)pmilc::daemon::settings_hash(c.scenario);
  } catch (const pmilc::config::ConfigError& e) {
    const std::string_view m = e.what();
    if (m.rfind("config error: ", 0) != 0 || !one_line(m)) std::abort();
  }
  return 0;
}
