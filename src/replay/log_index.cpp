#include "pmilc/replay/log_index.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <lcm/lcm-cpp.hpp>

namespace pmilc::replay {

namespace {

template <typename M>
bool decode(const lcm::LogEvent& e, M& m) {
  return m.decode(e.data, 0, static_cast<int>(e.datalen)) >= 0;
}

// Why a message on one of our channels does not decode: LCM prefixes each message with its type's
// fingerprint (8 bytes, big-endian), which changes with every field added (pmilc_state_t: and with it
// pmilc_event_t, which nests it).
template <typename M>
std::string undecodable(const lcm::LogEvent& e, const char* type) {
  char b[200];
  if (e.datalen >= 8) {
    const auto* d = static_cast<const unsigned char*>(e.data);
    std::uint64_t h = 0;
    for (int i = 0; i < 8; ++i) h = (h << 8) | d[i];
    const auto mine = static_cast<std::uint64_t>(M::getHash());
    if (h != mine) {
      std::snprintf(b, sizeof b, "message of another %s version (fingerprint 0x%016llx, this pmilc-replay reads 0x%016llx)",
                    type, static_cast<unsigned long long>(h), static_cast<unsigned long long>(mine));
      return b;
    }
  }
  std::snprintf(b, sizeof b, "a %s that does not decode (%d bytes: truncated or corrupt)", type, static_cast<int>(e.datalen));
  return b;
}

std::int64_t file_size(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<std::int64_t>(st.st_size) : -1;
}

}  // namespace

LogIndex scan_log(const std::string& path, const std::string& prefix) {
  LogIndex ix;
  ix.path = path;
  ix.prefix = prefix;
  const std::int64_t size = file_size(path);
  if (size < 0) throw LogError("pmilc-replay: " + path + ": no such file");
  lcm::LogFile log(path, "r");
  if (!log.good()) throw LogError("pmilc-replay: " + path + ": cannot open as an LCM log");
  const std::string st = prefix + "STATE", tr = prefix + "TRIAL", ev = prefix + "EVENT", bu = prefix + "BUFFERS",
                    co = prefix + "CONFIG";
  std::int64_t offset = 0;
  for (;;) {
    offset = static_cast<std::int64_t>(std::ftell(log.getFilePtr()));
    const lcm::LogEvent* e = log.readNextEvent();
    if (!e) break;
    if (ix.first_log_us == 0) ix.first_log_us = e->timestamp;
    ix.last_log_us = e->timestamp;
    auto bad = [&](const std::string& why) {
      if (ix.decode_errors++ == 0) ix.first_decode_error = e->channel + ": " + why;
    };
    if (e->channel == st) {
      pmilc_lcm::pmilc_state_t m;
      if (!decode(*e, m)) {
        if (ix.undecoded_states++ == 0) ix.first_undecoded_state = undecodable<pmilc_lcm::pmilc_state_t>(*e, "pmilc_state_t");
        bad(ix.first_undecoded_state);
        continue;
      }
      ++ix.states;
      TrialTicks& t = ix.ticks[m.trial];
      if (t.states == 0) t.first_k = m.k;
      else if (m.k != t.last_k + 1) t.contiguous = false;
      t.last_k = m.k;
      ++t.states;
      if (m.supervisor_state == pmilc_lcm::pmilc_state_t::SUPERVISOR_TRIPPED) t.tripped = true;
    } else if (e->channel == bu) {
      pmilc_lcm::pmilc_buffers_t m;
      if (!decode(*e, m)) { bad(undecodable<pmilc_lcm::pmilc_buffers_t>(*e, "pmilc_buffers_t")); continue; }
      ix.buffers_offset[m.trial] = offset;
    } else if (e->channel == tr) {
      pmilc_lcm::pmilc_trial_t m;
      if (!decode(*e, m)) { bad(undecodable<pmilc_lcm::pmilc_trial_t>(*e, "pmilc_trial_t")); continue; }
      ix.trials[m.trial] = m;
    } else if (e->channel == ev) {
      EventInfo info;
      info.log_us = e->timestamp;
      if (!decode(*e, info.msg)) { bad(undecodable<pmilc_lcm::pmilc_event_t>(*e, "pmilc_event_t")); continue; }
      ix.events.push_back(std::move(info));
    } else if (e->channel == co) {
      pmilc_lcm::pmilc_config_t m;
      if (!decode(*e, m)) { bad(undecodable<pmilc_lcm::pmilc_config_t>(*e, "pmilc_config_t")); continue; }
      if (!ix.config) ix.config = std::move(m);  // the first run's; a second start in one log is not replayed
    } else {
      ++ix.other_channels;  // LCM_SELF_TEST and other programs' traffic
    }
  }
  if (offset < size) ix.truncated_bytes = size - offset;
  // A log of another pmilc_state_t (an older pmilcd): no tick can be replayed; say why, not "no buffers".
  if (ix.states == 0 && ix.undecoded_states > 0)
    throw LogError("pmilc-replay: " + path + ": " + st + ": " + std::to_string(ix.undecoded_states) + " messages, none of " +
                   "this version; the first: " + ix.first_undecoded_state + ": recorded by an older (or newer) pmilcd; " +
                   "replay it with the pmilc-replay of that version");
  if (ix.states == 0 && ix.buffers_offset.empty() && ix.trials.empty() && !ix.config) {
    if (ix.decode_errors > 0)
      throw LogError("pmilc-replay: " + path + ": " + std::to_string(ix.decode_errors) +
                     " messages on pmilcd channels do not decode (" + ix.first_decode_error +
                     "): a log from another format version; replay it with the pmilc-replay of that version");
    throw LogError("pmilc-replay: " + path + ": no " + prefix + "* messages (channel prefix wrong? --prefix)");
  }
  return ix;
}

std::optional<pmilc_lcm::pmilc_buffers_t> load_buffers(const LogIndex& ix, std::int64_t trial) {
  const auto it = ix.buffers_offset.find(trial);
  if (it == ix.buffers_offset.end()) return std::nullopt;
  lcm::LogFile log(ix.path, "r");
  if (!log.good() || std::fseek(log.getFilePtr(), static_cast<long>(it->second), SEEK_SET) != 0)
    throw LogError("pmilc-replay: " + ix.path + ": cannot seek to the buffers of trial " + std::to_string(trial));
  const lcm::LogEvent* e = log.readNextEvent();
  pmilc_lcm::pmilc_buffers_t m;
  if (!e || !decode(*e, m)) throw LogError("pmilc-replay: " + ix.path + ": buffers of trial " + std::to_string(trial) + " unreadable");
  return m;
}

StateStream::StateStream(const LogIndex& ix) : log_(new lcm::LogFile(ix.path, "r")), channel_(ix.prefix + "STATE") {
  if (!log_->good()) {
    delete log_;
    throw LogError("pmilc-replay: " + ix.path + ": cannot open as an LCM log");
  }
}

StateStream::~StateStream() { delete log_; }

bool StateStream::next(pmilc_lcm::pmilc_state_t& out) {
  for (;;) {
    const lcm::LogEvent* e = log_->readNextEvent();
    if (!e) return false;
    if (e->channel == channel_ && decode(*e, out)) return true;
  }
}

std::int64_t first_replayable_trial(const LogIndex& ix) {
  for (const auto& [t, off] : ix.buffers_offset) {
    (void)off;
    const auto it = ix.ticks.find(t);
    if (it != ix.ticks.end() && it->second.first_k == 0) return t;
  }
  return 0;
}

std::string replayable_trials(const LogIndex& ix) {
  // Ranges of consecutive trials, "3-7, 9" (snprintf: GCC 12's -Wrestrict misfires on string +=).
  std::string s;
  char b[64];
  std::int64_t lo = -1, prev = -1;
  auto flush = [&] {
    if (lo < 0) return;
    if (prev != lo) std::snprintf(b, sizeof b, "%s%lld-%lld", s.empty() ? "" : ", ", static_cast<long long>(lo), static_cast<long long>(prev));
    else std::snprintf(b, sizeof b, "%s%lld", s.empty() ? "" : ", ", static_cast<long long>(lo));
    s.append(b);
  };
  for (const auto& [trial, off] : ix.buffers_offset) {
    (void)off;
    if (!ix.ticks.count(trial)) continue;
    if (lo >= 0 && trial == prev + 1) {
      prev = trial;
      continue;
    }
    flush();
    lo = prev = trial;
  }
  flush();
  return s.empty() ? std::string("none") : s;
}

}  // namespace pmilc::replay
