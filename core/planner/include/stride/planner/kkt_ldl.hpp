#pragma once
// The planner's linear solver for Ipopt's KKT systems (library stride_kkt_ldl, a shared object):
// a sparse LDL^T without numerical pivoting, ordered so that every pivot keeps its row's sign
// (see src/kkt_ldl.cpp). Ipopt 3.11 from Debian ships MUMPS only, and MUMPS spends ~60 M
// instructions per factorization of the planner's ~1000-row KKT matrix (bigger fronts, delayed
// pivots, per-call overhead) where ~2 M flops suffice. Ipopt reaches it through its HSL loader:
// solve() calls LSL_loadHSL on this library and selects linear_solver "ma27", so the library
// exports ma27id_/ma27ad_/ma27bd_/ma27cd_ with HSL MA27's calling convention (Fortran, 1-based
// triplets, state in the caller's arrays). It is not HSL code. The stride_kkt_ldl_* names below
// are the same functions, for tests (the ma27 names may bind to Ipopt's own loader stubs).

extern "C" {
void stride_kkt_ldl_init(int* icntl, double* cntl);
// info[4], info[5]: real and integer storage to give stride_kkt_ldl_factor.
void stride_kkt_ldl_analyse(int* n, int* nz, const int* irn, const int* icn, int* iw, int* liw, int* ikeep, int* iw1,
                            int* nsteps, int* iflag, int* icntl, double* cntl, int* info, double* ops);
// a holds the nz values on entry. info[0]: 0 ok, 3 singular (a zero pivot), -3/-4 iw/a too small
// (info[1] the size needed); info[14]: negative pivots (the inertia).
void stride_kkt_ldl_factor(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw, int* liw,
                           int* ikeep, int* nsteps, int* maxfrt, int* iw1, int* icntl, double* cntl, int* info);
// rhs is overwritten by the solution; w has maxfrt (= n) entries.
void stride_kkt_ldl_solve(int* n, double* a, int* la, int* iw, int* liw, double* w, int* maxfrt, double* rhs, int* iw1,
                          int* nsteps, int* icntl, int* info);
// A symbol of the library, to find its file (dladdr) for Ipopt's loader.
int stride_kkt_ldl_marker();
// The process keeps the symbolic analysis (elimination order, supernodes) of the last 8 patterns
// it factored: a later analysis of the same pattern (a new Ipopt solve of the same layout) takes
// them instead of ordering again. Clearing makes the next solves analyse from scratch; hits
// counts analyses and first factorizations served from it since the last clear.
void stride_kkt_ldl_clear_cache();
int stride_kkt_ldl_cache_hits();
}
