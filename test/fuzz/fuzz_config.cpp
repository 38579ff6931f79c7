// Fuzz target: the strict TOML config reader (src/config): Document::parse +
// read_scenario + finish on arbitrary text (what load_scenario does after reading the file). The only acceptable failure is
// pmilc::config::ConfigError, whose message is one line starting "config error: ".
// Any other exception escapes and libFuzzer reports it as a crash.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "pmilc/config/reader.hpp"
#include "pmilc/config/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const pmilc::config::Document doc = pmilc::config::Document::parse(text, "fuzz.toml");
    const pmilc::config::Scenario s = pmilc::config::read_scenario(doc);
    // As load_scenario: the daemon's sections are read by the daemon (not fuzzed here).
    doc.ignore_sections({"supervisor", "telemetry", "persistence", "realtime", "backend", "daemon", "commands"});
    doc.finish();
    (void)s;
  } catch (const pmilc::config::ConfigError& e) {
    const std::string_view m = e.what();
    if (m.rfind("config error: ", 0) != 0 || m.find('\n') != std::string_view::npos) std::abort();
  }
  return 0;
}
