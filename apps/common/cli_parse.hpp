// One way for every pmilc executable to end a command-line parse: --help/--version print and
// exit 0; any bad flag or value prints ONE line "prog: reason (see --help)" on stderr and exits 2
// (CLI11's own messages can span lines; a wrapper script greps one line).
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <optional>
#include <string>

namespace pmilc::apps {

// std::nullopt: parsed, carry on. Otherwise: the process exit code (the message is already printed).
[[nodiscard]] inline std::optional<int> parse_cli(CLI::App& app, int argc, char** argv, const char* prog) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // CallForHelp / CallForAllHelp / CallForVersion
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n' || c == '\r') c = ' ';
    std::fprintf(stderr, "%s: %s (see --help)\n", prog, what.c_str());
    return 2;
  }
  return std::nullopt;
}

}  // namespace pmilc::apps
