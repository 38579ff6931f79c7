// pmilc-replay LOG [--verify] [--config FILE] [--from-trial I] [--to-trial J] [--csv DIR] [--json FILE]
// Exit codes: 0 identical (or what-if done); 1 --verify found a difference;
// 2 bad command line, config or log (one line); 3 the log is incomplete for --verify.
#include <CLI/CLI.hpp>
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "cli_parse.hpp"
#include "pmilc/config/reader.hpp"
#include "pmilc/replay/verify.hpp"
#include "pmilc/replay/what_if.hpp"

namespace {

void describe(const pmilc::replay::LogIndex& ix) {
  std::fprintf(stderr, "pmilc-replay: %s: %" PRId64 " states, %zu trials with ticks, %zu with buffers, %zu summaries, %zu events%s\n",
               ix.path.c_str(), ix.states, ix.ticks.size(), ix.buffers_offset.size(), ix.trials.size(), ix.events.size(),
               ix.config ? ", config recorded" : ", no config record");
  if (ix.other_channels > 0)
    std::fprintf(stderr, "pmilc-replay: skipped %" PRId64 " events on other channels (LCM_SELF_TEST, …)\n", ix.other_channels);
  if (ix.decode_errors > 0)
    std::fprintf(stderr, "pmilc-replay: %" PRId64 " undecodable messages (first: %s) ignored\n", ix.decode_errors,
                 ix.first_decode_error.c_str());
  if (ix.truncated_bytes > 0)
    std::fprintf(stderr, "pmilc-replay: the last event is truncated (%" PRId64 " bytes, logger stopped mid-write): ignored\n",
                 ix.truncated_bytes);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pmilc-replay: verify a pmilcd LCM log bit for bit, or replay it with another law (what-if)"};
  std::string log, config, csv, json, prefix = "PMILC_";
  bool verify = false;
  std::int64_t from = 0, to = 0;
  app.add_option("LOG", log, "LCM log written by lcm-logger")->required();
  app.add_flag("--verify", verify, "replayed commands must equal the logged ones bit for bit");
  app.add_option("--config", config, "what-if: this config's law and gains in closed loop on the sim plant");
  app.add_option("--from-trial", from, "first trial to replay (default: first with logged buffers)");
  app.add_option("--to-trial", to, "last trial to replay (default: last in the log)");
  app.add_option("--csv", csv, "write per-tick CSV files into this directory");
  app.add_option("--json", json, "write a JSON summary to this file");
  app.add_option("--prefix", prefix, "channel prefix (telemetry.channel_prefix)");
  if (const auto rc = pmilc::apps::parse_cli(app, argc, argv, "pmilc-replay")) return *rc;
  if (verify == !config.empty()) {
    std::fprintf(stderr, "pmilc-replay: give exactly one of --verify or --config FILE\n");
    return 2;
  }
  try {
    const pmilc::replay::LogIndex ix = pmilc::replay::scan_log(log, prefix);
    describe(ix);
    if (verify) {
      pmilc::replay::VerifyOptions o;
      o.from_trial = from;
      o.to_trial = to;
      o.csv_dir = csv;
      const pmilc::replay::VerifyResult r = pmilc::replay::verify(ix, o);
      const double rate = r.seconds > 0 ? static_cast<double>(r.ticks) / r.seconds : 0.0;
      std::printf("%s\n", r.message.c_str());
      std::printf("replay speed: %" PRId64 " ticks in %.3f s = %.0f ticks/s (log read + decode + law)\n", r.ticks, r.seconds,
                  rate);
      if (!json.empty()) {
        std::ofstream j(json);
        const char* st = r.status == pmilc::replay::VerifyStatus::identical ? "identical"
                         : r.status == pmilc::replay::VerifyStatus::differs ? "differs" : "incomplete";
        char b[512];
        std::snprintf(b, sizeof b,
                      "{\"status\": \"%s\", \"ticks\": %" PRId64 ", \"first_trial\": %" PRId64 ", \"last_trial\": %" PRId64
                      ", \"seconds\": %.6f, \"ticks_per_s\": %.1f, \"trial\": %" PRId64 ", \"k\": %d, \"what\": \"%s\", "
                      "\"logged\": %.17g, \"replayed\": %.17g, \"theta_swaps\": %" PRId64 "}\n",
                      st, r.ticks, r.first_trial, r.last_trial, r.seconds, rate, r.trial, r.k, r.what.c_str(), r.logged,
                      r.replayed, r.theta_swaps);
        j << b;
      }
      return r.status == pmilc::replay::VerifyStatus::identical ? 0 : r.status == pmilc::replay::VerifyStatus::differs ? 1 : 3;
    }
    pmilc::replay::WhatIfOptions o;
    o.config_path = config;
    o.from_trial = from;
    o.to_trial = to;
    o.csv_dir = csv;
    const pmilc::replay::WhatIfResult r = pmilc::replay::what_if(ix, o);
    pmilc::replay::print_what_if(std::cout, r);
    std::printf("what-if speed: %" PRId64 " ticks in %.3f s = %.0f ticks/s (law + sim plant)\n", r.ticks, r.seconds,
                r.seconds > 0 ? static_cast<double>(r.ticks) / r.seconds : 0.0);
    if (!json.empty()) {
      std::ofstream j(json);
      j << "{\"law\": \"" << r.law << "\", \"first_trial\": " << r.first_trial << ", \"max_abs_z1\": [";
      for (std::size_t i = 0; i < r.what_if.size(); ++i) j << (i ? ", " : "") << r.what_if[i].max_abs_z1;
      j << "], \"logged_max_abs_z1\": [";
      for (std::size_t i = 0; i < r.logged.size(); ++i) j << (i ? ", " : "") << r.logged[i].max_abs_z1;
      j << "]}\n";
    }
    return 0;
  } catch (const pmilc::replay::LogError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const pmilc::config::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pmilc-replay: %s\n", e.what());
    return 2;
  }
}
