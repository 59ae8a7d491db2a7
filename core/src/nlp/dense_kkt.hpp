// A dense symmetric-indefinite KKT solver for Ipopt, plugged in through the MA27 interface.
//
// Debian's Ipopt 3.11 ships MUMPS as its only linear solver. Our convex steps are small (KKT
// systems of 50-400 rows) and MUMPS's per-factorisation bookkeeping (option parsing, memory
// estimates, workspace allocation) costs far more than the arithmetic: it was most of an S2DC
// solve. Ipopt's HSL loader lets an application install its own MA27 routines
// (LSL_setMA27); these implement MA27's calling convention with LAPACK's Bunch-Kaufman LDL^T
// (dsytrf/dsytrs) on a dense copy of the matrix, report the inertia Ipopt needs (negative
// eigenvalues from the 1x1 and 2x2 pivots) and flag rank deficiency (pivots below
// n * eps * max|a_ij|) so Ipopt regularises as it would with MA27. All state lives in the
// arrays Ipopt passes (no globals), so the routines are re-entrant.
#pragma once

namespace hetuav::nlp {

/// Installs the dense routines as Ipopt's MA27 (idempotent; call before selecting "ma27").
void install_dense_kkt_solver();

/// Largest KKT order (bounded by n + 2 m) given to the dense routines under LinearSolver::kAuto;
/// larger systems go to MUMPS, whose sparse factorisation wins there (a dense LDL^T of order
/// 270 was still 1.3x faster than MUMPS per Ipopt iteration on scale-10; its cost grows as n^3).
inline constexpr int kDenseKktMaxOrder = 400;

namespace dense_kkt_detail {
// Exposed for tests: MA27-convention entry points (1-based triplets, duplicates summed).
void analyse(int* n, int* nz, const int* irn, const int* icn, int* iw, int* liw, int* ikeep,
             int* iw1, int* nsteps, int* iflag, int* icntl, double* cntl, int* info, double* ops);
void factorise(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int* ikeep, int* nsteps, int* maxfrt, int* iw1, int* icntl, double* cntl,
               int* info);
void solve(int* n, double* a, int* la, int* iw, int* liw, double* w, int* maxfrt, double* rhs,
           int* iw1, int* nsteps, int* icntl, double* cntl);
}  // namespace dense_kkt_detail

}  // namespace hetuav::nlp
