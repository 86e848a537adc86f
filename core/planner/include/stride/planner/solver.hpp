#pragma once
// Solving a TrajectoryProblem with Ipopt 3.11. A fresh IpoptApplication is made for every solve,
// so no state (CPU-time counters, options, scaling) leaks from one solve to the next. The one
// thing the process keeps is the LDL^T's symbolic analysis per KKT pattern (an elimination order
// and its supernodes, kkt_ldl.hpp): it changes rounding, not the problem or the algorithm.
//
// The KKT systems go to the planner's own sparse LDL^T (kkt_ldl.hpp, linear_solver "ldl") by
// default. Measured on trot_1.2s_flat (0.3 m goal, 356 variables, 417 constraints, 24 iterations
// from the naive guess, the same with either solver; callgrind instruction counts, so
// independent of the machine's load): MUMPS 104.8 M instructions per iteration (one
// factorization ~61 M: 8 Mflops with delayed pivots and 80 k factor entries; ~13 back-solves of
// ~2.9 M each), ldl 36.4 M (factorization ~20 M, 44 k entries, 4.1 Mflops; back-solves ~0.7 M).
// Session 3 (supernodal right-looking LDL^T with AVX2/FMA kernels, see kkt_ldl.cpp; same run,
// callgrind instructions inside OptimizeTNLP, 24 iterations either way): SolverOptions{}
// 870 M -> ~460 M per solve (factorization 21.0 -> 7.2 M, back-solve 0.63 -> 0.39 M);
// coldStartOptions() ~360 M (15 M per iteration: 25 factorizations of ~9 M with the 12 L-BFGS
// rows, 50 back-solves, ~100 M in Ipopt itself and ~37 M in our evaluations).
// Session 4, where a coldStartOptions() solve of trot_1.2s_flat goes (callgrind, first solve in
// a process, 358.9 M instructions before this session's changes): KKT factorizations 65 % (25 of
// them: the least-squares multipliers' and one per iteration; ~8 M each, of which the 12 dense
// L-BFGS rows of limited_memory_aug_solver extended add ~23 % of the flops; the first one also
// made the value-based order and the supernodes, 27 M, after the analysis's structural AMD for
// the array sizes, 9 M), back-solves 6 % (50), Ipopt copying J and the diagonals into the
// augmented matrix 5 %, our constraint and Jacobian evaluations 10 % (29 and 25 calls), Ipopt's
// own vector work, allocations and timers ~13 % (plus ~700 getrusage calls, ~3 % of the wall
// time). No restoration phase; second-order corrections in iterations 17-21; the L-BFGS update is
// 2 %. The iterations are spent on primal feasibility: inf_pr (Ipopt's) is 1e-1..1e-2 up to
// iteration 23 and 6.7e-5 at 24, when inf_du is 3e-4, so no termination tolerance can end the
// solve earlier at constr_viol_tol 1e-4. Iteration counts are chaotic in rounding here
// (trot_2.4s_step_0.2m took 99, 77 or 116 iterations with KKT changes that only move rounding;
// replacing std::pow by products in the superquadric made it miss its 200-iteration cap), so
// the changes of this session keep the iterates and cut the cost per iteration: kernels that
// actually run AVX2 on this CPU (the arch=haswell clones had fallen back to SSE2), one
// equilibration pass, four-column register-blocked updates, and the symbolic analysis reused
// across solves of one pattern (the bench's runs, the MPC's cycles; first_run_ms in the bench).
// Session 5 (callgrind, one later coldStartOptions() solve of trot_1.2s_flat, 24 iterations
// throughout): 309.8 M -> 253.8 M instructions. Ipopt's task timers made ~7,400 getrusage calls
// per solve, kernel time callgrind does not count: now bound to a vDSO clock (ipopt_solver.cpp),
// 13-15 % less CPU time alone. fast_step_computation in coldStartOptions() skips the step
// residuals (-4 %). Not kept: four-column panels and merged small sibling supernodes in the
// LDL^T (7.82 -> 6.23 M instructions per factorization; trot_1.2s_flat median 26.7 ms against
// 35.1 without, same quiet machine): they change only rounding, and with them three lockstep SIL
// tests fell (the 5.5-minute trot, the 150 N push, the walk down the 0.20 m step) that pass
// without; other merge limits moved which ones fell (commits 0f95272-4cb8071). Ipopt options that change the iterates
// (mu_init, mu_oracle, quality-function settings, adaptive_mu_globalization, bound pushes,
// L-BFGS history, update type and initialization, nlp scaling, alpha_for_y, corrector types,
// least-squares initializations; ~60 tried) gave no fewer than 24 iterations; nor did the naive
// guess's cubic base profile (37).
// Earlier levers, measured with MUMPS:
//  - OpenBLAS cut MUMPS's instructions by 37 %; with ldl it changes nothing measurable.
//  - Exact Hessian (exact_hessian, tested against finite differences): the Lagrangian is strongly
//    indefinite (bilinear p x f, durations); Ipopt needs delta_w ~ 1e2..1e4 and several
//    factorizations per iteration. With a monotone barrier it takes as many iterations as
//    L-BFGS (24), at ~3x the cost each; adaptive mu: no convergence. Cost-only Hessian: none.
//  - limited_memory_max_history 3: no convergence; 4: 26 iterations at 8 % fewer instructions
//    each (no gain); 10-20: more iterations and dearer ones. limited_memory_aug_solver extended:
//    -6 %. mu_oracle loqo/probing, mu_init, alpha_for_y, bound_push: no fewer iterations.
//  - MUMPS options (pivot order, scaling, pivtol, ICNTL(12) via a shim): 4.4..8 Mflops, +-20 %.
//  - Restricting each time-sampled row to the polynomials it can reach within the duration bounds
//    halved the Jacobian (20.6 k -> 10.2 k non-zeros) and the iterations (57 -> 47 at the time).
// Pass other Ipopt options through SolverOptions::ipopt_options to try more.

#include <stride/planner/problem.hpp>
#include <stride/planner/solution.hpp>

#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace stride::planner {

struct SolverOptions {
  int max_iterations = 100;
  double tolerance = 1e-3;            // Ipopt tol (scaled overall NLP error)
  double constraint_tolerance = 1e-4; // Ipopt constr_viol_tol and our "converged" test (unscaled)
  double dual_tolerance = 1.0;        // Ipopt dual_inf_tol
  double max_wall_time_s = 0.0;       // > 0: stop after this much wall time (off by default)
  // eval_h (exact Hessian of the Lagrangian); measured slower here (indefinite, heavy inertia
  // correction), so the default is Ipopt's limited-memory quasi-Newton.
  bool exact_hessian = false;
  // With exact_hessian: leave the constraints' curvature out (cost Hessian only).
  bool objective_only_hessian = false;
  // With exact_hessian: > 0 adds this times the identity to the Lagrangian's Hessian (a
  // Levenberg-Marquardt damping: a fixed point of the iteration is still a KKT point; the
  // tangential steps are shorter).
  double hessian_damping = 0.0;
  // > 0: Ipopt sees each force variable multiplied by this (user scaling; rows and objective
  // scaled as Ipopt's gradient-based method would, in those units). 0: Ipopt's gradient-based
  // scaling of rows and objective, variables unscaled.
  double force_variable_scale = 0.0;
  // Evaluate each iterate's max constraint violation into IterationRecord::max_violation (one
  // constraint evaluation per iteration).
  bool record_iterate_violation = false;
  int limited_memory_max_history = 6; // used when exact_hessian is false
  int print_level = 0;
  // "ldl": the planner's own sparse LDL^T (kkt_ldl.hpp) through Ipopt's MA27 interface; "mumps":
  // Ipopt's MUMPS. If the LDL^T cannot be loaded, solve() falls back to MUMPS and says so in
  // SolverStats::linear_solver.
  std::string linear_solver = "ldl";
  // Return the least-violating iterate (max unscaled constraint violation) when the last one is
  // worse, e.g. when the iteration cap stops Ipopt between a feasible iterate and a worse one
  // (MPC cycles with N = 10). The status stays Ipopt's.
  bool return_best_iterate = true;
  // With best_iterate_default_limit > 0, "least violating" is measured relative to per-group
  // limits (TrajectoryProblem::relativeViolation), the way a caller that accepts by group judges.
  std::vector<std::pair<std::string, double>> best_iterate_group_limits;
  double best_iterate_default_limit = 0.0;
  // Warm start: small bound pushes and mu_init = warm_start_mu; with duals of matching sizes also
  // Ipopt's warm_start_init_point (primal and dual start).
  bool warm_start = false;
  double warm_start_mu = 1e-4;
  // Ipopt min_refinement_steps. Ipopt's default, 1, refines every step's solution once; with 0
  // it refines only when the residual asks for it (the LDL^T's solves are accurate enough here):
  // one back-solve and one residual less per step, the same iterates on the bench cases.
  int min_refinement_steps = 1;
  // Any further Ipopt options, applied last: ("name", "value"); numeric and integer values are
  // recognised by parsing.
  std::vector<std::pair<std::string, std::string>> ipopt_options;
};

// The options for a solve from a naive guess (stride_bench planner, the planner's solve tests):
// the defaults with min_refinement_steps = 0 and Ipopt's limited_memory_aug_solver "extended"
// (the L-BFGS update's 2 x history columns become rows of the KKT matrix, 1021 instead of 1009
// on trot_1.2s_flat: one factorization ~2 M instructions dearer, but no 12 extra back-solves per
// iteration; the same iterates on 5 of the 6 bench cases), and fast_step_computation "yes"
// (Ipopt takes each step's solution without computing its residual, so it neither refines it
// nor raises the pivot tolerance for it: the same iterations, final costs and violations on
// the 6 bench cases, 4 % fewer instructions per solve of trot_1.2s_flat). The MPC keeps SolverOptions{} (its
// closed loop was tuned on those). Tried and not taken: slack_bound_push/frac 1e-4 made trot_2.4s_step_0.2m
// converge in 61-67 iterations whatever the KKT solver's rounding, but trot_step_up_box and it
// then end in plans whose swing feet dip 4 cm into the ground between samples.
SolverOptions coldStartOptions();

// Asked once per Ipopt iteration (intermediate_callback) for the newest initial state. Return
// true when *target was updated. Called on the solver's thread.
class InitialStateProvider {
 public:
  virtual ~InitialStateProvider() = default;
  virtual bool update(int iteration, InitialStateTarget* target) = 0;
};

struct IterationRecord {
  int iteration = 0;
  double cost = 0.0;
  // What Ipopt 3.11's intermediate callback gets: the primal infeasibility of its internal
  // scaled problem (rows times their gradient-based factors, inequality rows against their
  // slacks). Not the inf_pr column Ipopt prints: that is max_violation's unscaled measure.
  double inf_pr = 0.0;
  // With SolverOptions::record_iterate_violation: the iterate's own max constraint violation
  // (TrajectoryProblem::maxViolation, our units), the same as Ipopt's printed inf_pr to its 3
  // printed digits (test SolveApi.RecordedViolationIsTheInfPrIpoptPrints; in a Fig. 7 case the
  // callback's value differed by up to 5 decades). NaN when not recorded (and in the restoration
  // phase).
  double max_violation = std::numeric_limits<double>::quiet_NaN();
  double inf_du = 0.0;
  double mu = 0.0;
  double wall_ms = 0.0;  // since the solve started
};

struct SolverStats {
  int iterations = 0;
  bool converged = false;    // Ipopt succeeded (or acceptable) and max violation <= constraint_tolerance
  int ipopt_status = 0;      // Ipopt::SolverReturn / ApplicationReturnStatus as an int
  std::string status;        // readable
  double solve_ms = 0.0;     // wall time of OptimizeTNLP
  double solve_cpu_ms = 0.0; // CPU time of this thread in OptimizeTNLP (robust to a loaded machine)
  double total_ms = 0.0;     // including making and initializing the application
  double final_cost = 0.0;
  double final_inf_pr = 0.0; // our unscaled max constraint violation at the returned point
  int returned_iteration = 0;  // the iteration whose point is returned (see return_best_iterate)
  std::string worst_group;   // constraint group of that violation
  std::string linear_solver; // the KKT solver used ("ldl", "mumps", or why not ldl)
  std::vector<IterationRecord> per_iteration;
};

// Primal and dual values of a point, for warm starts.
struct PrimalDual {
  std::vector<double> x, z_lower, z_upper, lambda;
};

struct SolveResult {
  Solution solution;
  SolverStats stats;
  PrimalDual point;
};

// Solves from the primal guess x0 (size numVariables()). With options.warm_start and duals
// whose sizes match, Ipopt starts from those duals too. Never throws for a failed solve: the
// status says what happened; throws std::invalid_argument for a guess of the wrong size or with
// a non-finite value, and for an ipopt_options entry Ipopt refuses.
SolveResult solve(TrajectoryProblem& problem, const std::vector<double>& x0, const SolverOptions& options,
                  InitialStateProvider* provider = nullptr, const PrimalDual* duals = nullptr);

}  // namespace stride::planner
