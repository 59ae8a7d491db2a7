// A symmetric-indefinite KKT solver for Ipopt, plugged in through the MA27 interface.
//
// Debian's Ipopt 3.11 ships MUMPS as its only linear solver. Our convex steps are small (KKT
// systems of 50-400 rows) and MUMPS's per-factorisation bookkeeping (option parsing, memory
// estimates, workspace allocation) costs far more than the arithmetic. Ipopt's HSL loader lets
// an application install its own MA27 routines (LSL_setMA27); these implement MA27's calling
// convention and report the inertia Ipopt needs (negative eigenvalues) and rank deficiency.
//
// Two factorisations, chosen per call:
// - Sparse (the default for sparse systems): a right-looking LDL^T held in a dense array that
//   only touches the pattern, with the pivots chosen as it goes: the remaining node of least
//   degree (minimum-degree ordering, fill tracked in bitsets) whose 1x1 pivot passes MA27's
//   threshold test |a_kk| >= u max_i |a_ik| (u = Ipopt's ma27_pivtol, raised by Ipopt when a
//   solve is inaccurate), else a 2x2 pivot with its largest off-diagonal neighbour passing
//   MA27's 2x2 test. Ipopt's KKT matrices are very sparse (a slack row per constraint, block-
//   diagonal Hessians) and their fill is small, so this is far cheaper than a dense LDL^T. Once
//   the remaining nodes are nearly a clique (the precoder blocks at the end), or none of them
//   passes the tests (zero or tiny pivots, e.g. a singular system), their Schur complement is
//   gathered and factorised by Bunch-Kaufman, which pivots it and judges its rank (pivots that
//   are exactly zero, as in MUMPS).
// - Dense: LAPACK's Bunch-Kaufman LDL^T (dsytrf/dsytrs) on the whole matrix, for dense patterns.
// Inertia comes from the signs of the 1x1 pivots and the eigenvalue signs of the 2x2 ones. All
// state lives in the arrays Ipopt passes and in per-thread work arrays (no shared globals), so
// the routines are re-entrant.
#pragma once

namespace hetuav::nlp {

/// Installs the dense routines as Ipopt's MA27 (idempotent; call before selecting "ma27").
void install_sparse_ldlt_solver();

/// Largest KKT order (bounded by n + 2 m) given to these routines under LinearSolver::kAuto;
/// larger systems go to MUMPS (these hold an n x n array whatever the sparsity: 18 MB at the
/// bound). With the sparse factorisation, S2DC steps of orders 400-1500 (expert-motion scale-6
/// and scale-8 slots, 27-31 served GTs) ran 1.8x faster here than with MUMPS.
inline constexpr int kSparseLdltMaxOrder = 1500;

namespace sparse_ldlt_detail {
/// Which factorisation factorise() uses: kAuto = sparse for sparse patterns and for every order
/// above 400, else dense.
enum class Method { kAuto, kSparse, kDense };
/// Which one a factorisation used (read from the integer workspace after factorise()).
Method method_used(const int* iw);
/// Order of the sparse factorisation's dense tail (0: none or dense method).
int tail_order(const int* iw);

// Exposed for tests: MA27-convention entry points (1-based triplets, duplicates summed).
void analyse(int* n, int* nz, const int* irn, const int* icn, int* iw, int* liw, int* ikeep,
             int* iw1, int* nsteps, int* iflag, int* icntl, double* cntl, int* info, double* ops);
void factorise(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int* ikeep, int* nsteps, int* maxfrt, int* iw1, int* icntl, double* cntl,
               int* info);
/// factorise() with the method forced (kSparse still falls back to dense when it must).
/// `ikeep` (MA27's, 3n ints; analyse() marks it): where given, a factorisation of the same
/// pattern in the same a and iw arrays after a sparse one clears only the entries that one
/// wrote instead of filling the whole n x n array with zeros.
void factorise_with(Method method, int* n, int* nz, const int* irn, const int* icn, double* a,
                    int* la, int* iw, int* liw, double* cntl, int* info, int* ikeep = nullptr);
void solve(int* n, double* a, int* la, int* iw, int* liw, double* w, int* maxfrt, double* rhs,
           int* iw1, int* nsteps, int* icntl, double* cntl);
}  // namespace sparse_ldlt_detail

}  // namespace hetuav::nlp
