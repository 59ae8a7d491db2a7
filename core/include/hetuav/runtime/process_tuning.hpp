// Process-wide settings under which the precoders run fast. Linking or using core changes
// nothing in the process: a program calls tune_process() once (the project's executables, tests
// and benches do, through the hetuav_process library, which also carries the getrusage
// override below); an application that embeds core decides for itself.
#pragma once

namespace hetuav {

/// Sets what the Ipopt-based precoders want of the process, once (later calls do nothing):
/// - glibc keeps freed memory in the heap: MUMPS allocates and frees its factorisation workspace
///   at every Ipopt iteration, and with glibc's defaults a large block is an mmap (or the heap
///   top is trimmed), so every iteration pays page faults and TLB shootdowns (about 40 % of a
///   small S2DC solve went to the kernel; solves 1.65x faster with identical results);
/// - the BLAS pool is limited to one thread unless the application or the environment chose a
///   count (limit_blas_threads_by_default, runtime/blas_threads.hpp).
void tune_process();

/// Whether the calling thread is inside an Ipopt solve of the precoders. hetuav_process's
/// getrusage override answers from a cheap clock while it is.
bool inside_ipopt_solve() noexcept;

}  // namespace hetuav
