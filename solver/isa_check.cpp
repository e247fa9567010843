// The CPU check of a build for RISER_ISA (top-level CMakeLists.txt): every other file of the
// program may use that instruction set's instructions anywhere, static initialisers included, so
// on a CPU without them the program would die of SIGILL at some unpredictable point. This file
// alone is compiled for the x86-64 baseline, and its check is a constructor of the first priority,
// which runs before the program's other static initialisers. It stops with a message and exit
// code 70 (EX_SOFTWARE) instead.
#include <unistd.h>

namespace {

[[maybe_unused]] constexpr char kMessage[] =
#ifdef RISER_ISA_NAME
    "riser: this build is for x86-64 instruction set " RISER_ISA_NAME
    " (CMake option RISER_ISA), which this CPU does not support. Rebuild on this machine"
    " (-DRISER_ISA=auto), or with -DRISER_ISA=x86-64-v3 for any AVX2 CPU or -DRISER_ISA=x86-64"
    " for any x86-64 CPU. x86-64-v3 and x86-64-v4 builds give a run the same bits; an x86-64"
    " baseline build gives other bits.\n";
#else
    "";
#endif

__attribute__((constructor(101))) void RequireBuildInstructionSet() {
#if defined(RISER_ISA_NAME) && defined(__x86_64__)
  __builtin_cpu_init();
  if (!__builtin_cpu_supports(RISER_ISA_NAME)) {
    [[maybe_unused]] const ssize_t written = write(2, kMessage, sizeof kMessage - 1);
    _exit(70);
  }
#endif
}

}  // namespace
