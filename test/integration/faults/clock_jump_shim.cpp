// LD_PRELOAD shim for the fault campaign's wall-clock-jump case (fault_campaign.py
// clock_jump). A process cannot safely step the host's CLOCK_REALTIME on a shared box,
// and a time namespace offsets only CLOCK_MONOTONIC/BOOTTIME, so the jump is simulated
// here for the process itself: CLOCK_REALTIME as seen through clock_gettime,
// gettimeofday and time() steps +1 h at 0.6 s after load and −2 h at 1.2 s. Every
// clock_nanosleep is counted by clock id; the counts go to $PMILC_CLOCK_SHIM_LOG at exit.
// Limit: only calls through these libc symbols are seen (a raw syscall would not be).
#include <dlfcn.h>
#include <sys/time.h>
#include <time.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

using gettime_fn = int (*)(clockid_t, timespec*);
using nanosleep_fn = int (*)(clockid_t, int, const timespec*, timespec*);

template <class F>
F next(const char* name) {
  void* p = dlsym(RTLD_NEXT, name);
  F f = nullptr;
  std::memcpy(&f, &p, sizeof f);  // object → function pointer without a pedantic cast
  return f;
}

std::atomic<std::uint64_t> sleeps_mono{0}, sleeps_other{0}, gettime_real{0};
std::atomic<int> jumps{0};
std::int64_t t0_ns = 0;

std::int64_t mono_ns() {
  static const gettime_fn real = next<gettime_fn>("clock_gettime");
  timespec ts{};
  real(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Offset of the simulated wall clock [s] at this moment.
std::int64_t offset_s() {
  const std::int64_t since = mono_ns() - t0_ns;
  const int j = since > 1'200'000'000 ? 2 : since > 600'000'000 ? 1 : 0;
  int seen = jumps.load();
  while (seen < j && !jumps.compare_exchange_weak(seen, j)) {
  }
  return j == 0 ? 0 : j == 1 ? 3600 : -3600;
}

__attribute__((constructor)) void init() {
  jumps.store(0);
  t0_ns = mono_ns();
}

__attribute__((destructor)) void report() {
  (void)offset_s();  // a jump time that passed without any wall-clock query still counts
  const char* path = std::getenv("PMILC_CLOCK_SHIM_LOG");
  if (!path) return;
  if (std::FILE* f = std::fopen(path, "w")) {
    std::fprintf(f, "jumps=%d\nnanosleep_monotonic=%llu\nnanosleep_other=%llu\ngettime_realtime=%llu\n", jumps.load(),
                 static_cast<unsigned long long>(sleeps_mono.load()), static_cast<unsigned long long>(sleeps_other.load()),
                 static_cast<unsigned long long>(gettime_real.load()));
    std::fclose(f);
  }
}

bool is_realtime(clockid_t c) { return c == CLOCK_REALTIME || c == CLOCK_REALTIME_COARSE; }

}  // namespace

extern "C" {

int clock_gettime(clockid_t c, timespec* ts) noexcept {
  static const gettime_fn real = next<gettime_fn>("clock_gettime");
  const int r = real(c, ts);
  if (r == 0 && is_realtime(c)) {
    ++gettime_real;
    ts->tv_sec += offset_s();
  }
  return r;
}

int gettimeofday(struct timeval* tv, void* tz) noexcept {
  timespec ts{};
  const int r = clock_gettime(CLOCK_REALTIME, &ts);
  if (tv) {
    tv->tv_sec = ts.tv_sec;
    tv->tv_usec = ts.tv_nsec / 1000;
  }
  (void)tz;
  return r;
}

time_t time(time_t* out) noexcept {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  if (out) *out = ts.tv_sec;
  return ts.tv_sec;
}

int clock_nanosleep(clockid_t c, int flags, const timespec* req, timespec* rem) {
  static const nanosleep_fn real = next<nanosleep_fn>("clock_nanosleep");
  if (c == CLOCK_MONOTONIC)
    ++sleeps_mono;
  else
    ++sleeps_other;
  return real(c, flags, req, rem);
}

}  // extern "C"
