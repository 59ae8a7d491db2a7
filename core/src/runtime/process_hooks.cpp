// The hetuav_process library: linked only into the project's programs (executables, tests,
// benches), never into core or the installed client package. A symbol that overrides the C
// library's cannot be switched on by a call, so it lives where only programs link it.
#include <dlfcn.h>
#include <sys/resource.h>
#include <time.h>

#include "hetuav/runtime/process_tuning.hpp"

// Ipopt 3.11 times every phase of every iteration with getrusage(RUSAGE_SELF) (its CpuTime and
// SysTime), dozens of system calls per iteration whose results only feed timing statistics we
// never print (3.14 added `timing_statistics no` for this). On a small S2DC step they were ~40 %
// of the solve (perf). Inside the precoders' Ipopt solves (this thread) getrusage answers from
// the vDSO monotonic clock as user time; every other call goes to the C library unchanged.
extern "C" int getrusage(__rusage_who_t who, struct rusage* usage) noexcept {
  if (hetuav::inside_ipopt_solve() && who == RUSAGE_SELF && usage) {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    *usage = {};
    usage->ru_utime.tv_sec = ts.tv_sec;
    usage->ru_utime.tv_usec = ts.tv_nsec / 1000;
    return 0;
  }
  using Fn = int (*)(__rusage_who_t, struct rusage*);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "getrusage"));
  if (!real) return -1;
  return real(who, usage);
}

namespace {

// A program that links this library runs tuned from its first line.
const bool g_tuned = [] {
  hetuav::tune_process();
  return true;
}();

}  // namespace
