// The BLAS thread pool (OpenBLAS on Debian, loaded by Ipopt/LAPACK and LibTorch).
//
// OpenBLAS starts a pool at load time that spin-waits (sched_yield) between calls. The precoders'
// LAPACK calls are tiny and serialised, so that pool only burns a core: with it, an S2DC run
// used 1.6 CPU-seconds per wall second; limited to one thread the same run took 19 % less wall
// time on 2 cores and half the CPU. The first Ipopt solve therefore limits the pool to one
// thread unless the application chose a count (set_blas_threads) or the environment did
// (OPENBLAS_NUM_THREADS / OMP_NUM_THREADS).
#pragma once

namespace hetuav {

/// Sets the BLAS pool size when the BLAS is OpenBLAS (found at run time); returns whether it
/// was. Marks the count as the application's choice, which the precoders then leave alone.
bool set_blas_threads(int threads);

/// Limits the pool to one thread unless the application or the environment chose a count.
/// Called by the Ipopt adapter before its first solve; idempotent.
void limit_blas_threads_by_default();

}  // namespace hetuav
