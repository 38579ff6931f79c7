// Every signal a shell, a supervisor or a resource limit can send that would kill the daemon
// by default becomes an orderly stop (issue 19 item 6): the handler only records the signal
// and sets the stop flag; the main thread then stops the loop, puts the valve at the safe
// pressure, saves the buffers and prints the summary, exactly as for SIGTERM. SIGHUP stops too
// (no reload: a supervisor restarts the daemon with the new config). SIGPIPE and SIGXFSZ are
// ignored: a closed stdout (`pmilcd … | head`) or a file-size limit turns into a failed write
// (EPIPE: the table is dropped; EFBIG: a failed save, exit 4), never a death between trials.
// Not handled: SIGKILL/SIGSTOP (cannot be) and the synchronous faults (SEGV, BUS, FPE, ILL,
// TRAP, ABRT, SYS: a bug, left to the default core dump).
#pragma once

#include <atomic>

namespace pmilcd {

// Installs the handlers; `stop` is set by any of them. Call before any thread starts.
void install_stop_signals(std::atomic<bool>* stop);

// The signal that asked for the stop (0: none yet).
[[nodiscard]] int stop_signal() noexcept;

}  // namespace pmilcd
