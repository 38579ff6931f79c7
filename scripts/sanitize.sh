#!/usr/bin/env bash
# The tests again under sanitizers (issue 7), each in its own Debug build directory:
#   asan: AddressSanitizer + UBSan, every C++ unit and integration test (ctest, all labels
#         but the Python-only pytest entries, which exercise no C++);
#   tsan: ThreadSanitizer, only the threaded parts: SPSC ring, LCM publisher, state file,
#         and the daemon's RT/persistence/telemetry threads (pmilcd under the integration
#         drivers pmilcd_sigkill|corrupt|mismatch|bad_input, and test_daemon_rt).
#   scripts/sanitize.sh [asan|tsan|all|ci] [build-root]     (defaults: all build-san)
# ci is what make test runs: both passes (ci = all; the name says who calls it). The ASan build
# is clang -O1 -g1 (GCC for TSan): -O0 makes the Eigen-heavy tests 5-10x slower under ASan, -O2 took 22.5 CPU-minutes
# to build here (checks nothing more), and -g1 (line tables) keeps file:line in every report at
# a fraction of -g's compile and link time.
# Exit status non-zero if any build or test fails. Prints the wall time of each part.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
what="${1:-all}"
broot="${2:-build-san}"
jobs="${JOBS:-$(nproc)}"
py="$root/.venv/bin/python"
site="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"

configure() {  # dir sanitizers [extra CXX flags] [C++ compiler]
  cmake -S . -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DPMILC_WERROR=ON -DPMILC_SANITIZE="$2" \
    ${4:+-DCMAKE_CXX_COMPILER="$4"} \
    -DCMAKE_CXX_FLAGS="${3:-}" -DCMAKE_CXX_FLAGS_DEBUG=-g1 -DPMILC_BUILD_BENCH=OFF -Dlcm_DIR="$site/lib/lcm/cmake" -DPMILC_PYTHON="$py" >/dev/null
}

# halt on the first report; leak checking on (ASan); UBSan with stack traces.
# verify_asan_link_order=0: pmilcd_fault_clock_jump LD_PRELOADs a clock shim ahead of libasan.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1:verify_asan_link_order=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/scripts/tsan-suppressions.txt"

run_asan() {
  local b="$broot/asan" t0=$SECONDS
  # -O1: Debug -O0 makes the Eigen-heavy tests 5-10x slower under ASan (SampledRcilc: minutes).
  # clang 14 (Debian's, also the fuzzers' compiler): the whole build took 8.7 CPU-min (4.6 min on 2
  # cores) against ≈ 16 CPU-min with GCC 12 (an Eigen-heavy source: 44 s vs 70 s), and its UBSan
  # has no vptr bug (pmilc_gcc_vptr_pmf_workaround is GCC-only).
  configure "$b" address,undefined -O1 clang++
  cmake --build "$b" -j "$jobs"
  # The lcm-cpp cb_func "invalid vptr" reports were GCC 12's -fsanitize=vptr miscompiling a
  # pointer-to-member call; the two sources that subscribe a member function build without the
  # vptr check only (pmilc_gcc_vptr_pmf_workaround, cmake/PmilcWarnings.cmake), so every test runs.
  # Not under ASan: the Python-only pytest entry, and the long numerical goal runs whose verdict is a
  # tracking figure the Release pass already checks and whose code (study runner, sampled law, NOILC
  # sweep) the shorter cases of the same suites run under ASan (BoxSweep.ThreadCountChangesNoBit,
  # RigGoals.OneSetOf…, SampledRcilc.*, Noilc.*): together 135 CPU-s of 451 under ASan, ≈ 1 min of CI.
  local skip='^python_tests$|^BoxSweep\..*OnTheBox$|^RigGoals\..*(mm|Drifts)'
  skip+='|^Noilc\.ToeplitzGramEqualsTheDenseProduct$|^IdentifyGoals\.'
  # And pmilcd_fault_sigkill_random (RUN_SERIAL, 44 s wall under ASan): SIGKILL at random moments tests the
  # state file's durability, which no sanitizer observes (a killed process runs no code); Release runs it.
  skip+='|^pmilcd_fault_sigkill_random$'
  if [ "$what" = ci ]; then
    # CI (make test): every C++ test (gtests, fuzz_replay, …) under ASan, but of the 96 process-level
    # drivers (a real pmilcd/pmilc-rig at 1 kHz in real time, mostly RUN_SERIAL: 330 of 379 CPU-s under
    # ASan at session 6) only one per daemon subsystem — state file, commands + HMAC, LCM garbage, both hw
    # links, corrupt frames, relink, replay with θ̂ swaps; the others are behaviour/timing checks the
    # Release pass runs. `make sanitize` (what=all) runs every driver under ASan.
    local drivers='^(pmilcd_|hw_e2e|replay_|stress_|telemetry_|ecosystem_|pmilc_|lcm_|can_|java|bench)'
    local core='^(pmilcd_(sigkill|corrupt|mismatch|bad_input|resume|hostile_command_auth|hostile_command_flood'
    core+='|fault_lcm_garbage|hw_unix_learn|hw_lcm_learn|hw_link_relink)|hw_e2e_unix_corrupt|replay_netns_theta)$'
    (cd "$b" && ctest --output-on-failure -j "$jobs" --timeout 900 -E "$skip|$drivers") || return 1
    (cd "$b" && ctest --output-on-failure -j "$jobs" --timeout 900 -R "$core")
  else
    (cd "$b" && ctest --output-on-failure -j "$jobs" --timeout 900 -E "$skip")
  fi
  echo "sanitize: asan+ubsan build and tests took $((SECONDS - t0)) s"
}

run_tsan() {
  local b="$broot/tsan" t0=$SECONDS
  local tests=(test_spsc_ring test_telemetry test_state_file)
  # gcc 12 warns that TSan does not model std::atomic_thread_fence; the accesses around
  # any fence are still checked, so keep building.
  configure "$b" thread -Wno-tsan
  # The daemon's threads too, when the daemon is part of the build.
  local daemon=0
  local targets; targets="$(ninja -C "$b" -t targets all 2>/dev/null || true)"
  if grep -q '^bin/pmilcd:' <<<"$targets"; then daemon=1; tests+=(test_daemon_rt test_snapshot_handover); fi
  cmake --build "$b" -j "$jobs" --target "${tests[@]}" $( ((daemon)) && echo pmilcd)
  # gcc 12's TSan cannot map its shadow with 28+ bits of mmap ASLR (Debian 12 default):
  # run without address randomisation (setarch -R, inherited by children); nothing else changes.
  local fail=0
  for t in "${tests[@]}"; do
    echo "sanitize: tsan $t"
    setarch "$(uname -m)" -R "$b/bin/$t" --gtest_brief=1 || fail=1
  done
  if ((daemon)); then
    echo "sanitize: tsan pmilcd integration drivers"
    # Not pmilcd_resume: TSan slows the 1 kHz loop into overruns, the supervisor trips and
    # tripped trials do not learn, so its "resumes at trial 6" expectation is timing-bound.
    (cd "$b" && setarch "$(uname -m)" -R ctest --output-on-failure -R '^pmilcd_(sigkill|corrupt|mismatch|bad_input)$') || fail=1
  fi
  echo "sanitize: tsan build and tests took $((SECONDS - t0)) s"
  return $fail
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  ci) run_tsan; run_asan ;;
  *) echo "usage: $0 [asan|tsan|all|ci] [build-root]" >&2; exit 2 ;;
esac
