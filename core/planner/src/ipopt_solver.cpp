// The only translation unit that includes Ipopt.
#include <stride/planner/solver.hpp>

#include <stride/planner/kkt_ldl.hpp>

#include <HSLLoader.h>
#include <IpIpoptApplication.hpp>
#include <IpDenseVector.hpp>
#include <IpIpoptData.hpp>
#include <IpRegOptions.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <IpUtils.hpp>

#include <dlfcn.h>

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <stdexcept>

// Ipopt 3.11 times each of its tasks (IpTimedTask.hpp, inline) with Ipopt::CpuTime() and
// Ipopt::SysTime(), one getrusage call each at every start and end: ~7,400 calls per solve of
// trot_1.2s_flat (callgrind), each a kernel entry that takes the run-queue lock. With these
// definitions bound instead, a solve took 13-15 % less CPU time (stride_bench planner, same run,
// 24 iterations either way). stride reads none of Ipopt's timings (print_timing_statistics no,
// no max_cpu_time; SolverStats measures its own clocks around OptimizeTNLP). libipopt calls both
// through its PLT, and the executable's symbols come first in the lookup (the linker exports
// these because libipopt's dynamic symbols name them; test_planner_solve checks the binding).
// CpuTime is wall-clock seconds from the vDSO, an upper bound of the CPU time (max_cpu_time, if
// ever set, would act as a wall-time limit); system time is not measured.
namespace Ipopt {
Number CpuTime() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
Number SysTime() { return 0.0; }
}  // namespace Ipopt

namespace stride::planner {

namespace {

using Clock = std::chrono::steady_clock;
using Ipopt::Index;
using Ipopt::Number;

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

class Tnlp final : public Ipopt::TNLP {
 public:
  Tnlp(TrajectoryProblem& problem, const std::vector<double>& x0, const SolverOptions& options,
       InitialStateProvider* provider, const PrimalDual* duals, SolverStats* stats, PrimalDual* out)
      : problem_(problem), x0_(x0), options_(options), provider_(provider), duals_(duals), stats_(stats), out_(out) {}

  Clock::time_point t_start;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = problem_.numVariables();
    m = problem_.numConstraints();
    nnz_jac_g = problem_.jacobianNonZeros();
    nnz_h_lag = options_.exact_hessian ? problem_.hessianNonZeros() + (options_.hessian_damping > 0.0 ? n : 0) : 0;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l, Number* g_u) override {
    problem_.variableBounds(x_l, x_u);
    problem_.constraintBounds(g_l, g_u);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U, Index m,
                          bool init_lambda, Number* lambda) override {
    if (init_x) std::copy(x0_.begin(), x0_.end(), x);
    const bool have = duals_ && static_cast<Index>(duals_->z_lower.size()) == n &&
                      static_cast<Index>(duals_->z_upper.size()) == n &&
                      static_cast<Index>(duals_->lambda.size()) == m;
    if (init_z) {
      if (!have) return false;
      std::copy(duals_->z_lower.begin(), duals_->z_lower.end(), z_L);
      std::copy(duals_->z_upper.begin(), duals_->z_upper.end(), z_U);
    }
    if (init_lambda) {
      if (!have) return false;
      std::copy(duals_->lambda.begin(), duals_->lambda.end(), lambda);
    }
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& obj) override {
    obj = problem_.cost(x);
    return std::isfinite(obj);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad) override {
    problem_.costGradient(x, grad);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    problem_.constraints(x, g);
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      const auto& r = problem_.jacobianRows();
      const auto& c = problem_.jacobianCols();
      for (Index k = 0; k < nele; ++k) {
        iRow[k] = r[static_cast<size_t>(k)];
        jCol[k] = c[static_cast<size_t>(k)];
      }
    } else {
      problem_.jacobianValues(x, values);
    }
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number obj_value, Number inf_pr, Number inf_du,
                             Number mu, Number, Number, Number, Number, Index, const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities*) override {
    // One copy of the iterate for both uses.
    const bool have_x =
        ip_data && (options_.return_best_iterate || options_.record_iterate_violation) && currentIterate(*ip_data);
    if (have_x && options_.return_best_iterate) recordIfBest(iter);
    IterationRecord rec;
    if (have_x && options_.record_iterate_violation) rec.max_violation = problem_.maxViolation(scratch_x_.data());
    rec.iteration = iter;
    rec.cost = obj_value;
    rec.inf_pr = inf_pr;
    rec.inf_du = inf_du;
    rec.mu = mu;
    rec.wall_ms = msSince(t_start);
    stats_->per_iteration.push_back(rec);
    if (provider_) {
      InitialStateTarget target = problem_.initialStateTarget();
      if (provider_->update(iter, &target)) {
        problem_.setInitialStateTarget(target);
        // The best iterate so far was scored against the old initial state: score it again, so
        // an iterate is only returned for being feasible with respect to the newest state.
        if (!best_x.empty()) best_violation = score(best_x.data());
      }
    }
    if (options_.max_wall_time_s > 0.0 && rec.wall_ms > 1000.0 * options_.max_wall_time_s) return false;
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number* z_L, const Number* z_U,
                         Index m, const Number*, const Number* lambda, Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    out_->x.assign(x, x + n);
    out_->z_lower.assign(z_L, z_L + n);
    out_->z_upper.assign(z_U, z_U + n);
    out_->lambda.assign(lambda, lambda + m);
    stats_->final_cost = obj_value;
    final_status_ = status;
  }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool, Index nele,
              Index* iRow, Index* jCol, Number* values) override {
    if (!options_.exact_hessian) return false;
    const Index own = problem_.hessianNonZeros();
    if (values == nullptr) {
      const auto& r = problem_.hessianRows();
      const auto& c = problem_.hessianCols();
      for (Index k = 0; k < own; ++k) {
        iRow[k] = r[static_cast<size_t>(k)];
        jCol[k] = c[static_cast<size_t>(k)];
      }
      // Damping entries after the problem's own (Ipopt sums duplicate positions).
      for (Index k = own; k < nele; ++k) iRow[k] = jCol[k] = k - own;
    } else {
      problem_.hessianValues(x, obj_factor, lambda, values, !options_.objective_only_hessian);
      for (Index k = own; k < nele; ++k) values[k] = options_.hessian_damping;
    }
    return true;
  }
  // With force_variable_scale > 0 (nlp_scaling_method user-scaling): Ipopt works on the force
  // variables multiplied by it; rows and objective get the factors Ipopt's gradient-based
  // method gives them at the start (largest gradient entry at most 100, in our units), so the
  // scaled rows, and with them inf_pr, are the same as without.
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling, bool& use_g_scaling,
                              Index m, Number* g_scaling) override {
    x_scaling_.assign(static_cast<std::size_t>(n), 1.0);
    for (const FootLayout& f : problem_.layout()->feet)
      for (int j = f.offset + foot_var::kForces; j < f.offset + f.size; ++j)
        x_scaling_[static_cast<std::size_t>(j)] = options_.force_variable_scale > 0.0 ? options_.force_variable_scale : 1.0;
    std::copy(x_scaling_.begin(), x_scaling_.end(), x_scaling);
    use_x_scaling = true;
    constexpr double kMaxGradient = 100.0;  // Ipopt's nlp_scaling_max_gradient default
    std::vector<double> grad(static_cast<std::size_t>(n));
    problem_.costGradient(x0_.data(), grad.data());
    double gmax = 0.0;
    for (double v : grad) gmax = std::max(gmax, std::abs(v));
    obj_scaling = gmax > kMaxGradient ? kMaxGradient / gmax : 1.0;
    std::vector<double> values(static_cast<std::size_t>(problem_.jacobianNonZeros())), row_max(static_cast<std::size_t>(m), 0.0);
    problem_.jacobianValues(x0_.data(), values.data());
    for (std::size_t e = 0; e < values.size(); ++e) {
      const auto r = static_cast<std::size_t>(problem_.jacobianRows()[e]);
      row_max[r] = std::max(row_max[r], std::abs(values[e]));
    }
    for (Index i = 0; i < m; ++i) {
      const double v = row_max[static_cast<std::size_t>(i)];
      g_scaling[i] = v > kMaxGradient ? kMaxGradient / v : 1.0;
    }
    use_g_scaling = true;
    return true;
  }
  Ipopt::SolverReturn final_status_ = Ipopt::UNASSIGNED;
  // The least-violating iterate seen (unscaled max violation), for return_best_iterate.
  std::vector<double> best_x;
  double best_violation = std::numeric_limits<double>::infinity();
  int best_iteration = -1;

 private:
  // Ipopt's current iterate in our variables and units into scratch_x_. Outside the restoration
  // phase it is a dense vector of our variables (no fixed variables are removed here), scaled
  // only with force_variable_scale; false in the restoration phase, whose iterate is not.
  bool currentIterate(const Ipopt::IpoptData& ip_data) {
    const Ipopt::SmartPtr<const Ipopt::IteratesVector> curr = ip_data.curr();
    if (!Ipopt::IsValid(curr)) return false;
    const auto* dx = dynamic_cast<const Ipopt::DenseVector*>(Ipopt::GetRawPtr(curr->x()));
    if (dx == nullptr || dx->Dim() != problem_.numVariables()) return false;
    scratch_x_.resize(static_cast<size_t>(dx->Dim()));
    if (dx->IsHomogeneous())
      std::fill(scratch_x_.begin(), scratch_x_.end(), dx->Scalar());
    else
      std::copy(dx->Values(), dx->Values() + dx->Dim(), scratch_x_.begin());
    if (!x_scaling_.empty())
      for (std::size_t j = 0; j < scratch_x_.size(); ++j) scratch_x_[j] /= x_scaling_[j];
    return true;
  }
  // With a provider the target may change between iterations, so each iterate is scored when
  // it comes (against the target of its time; the best so far again when the target moves).
  // Without one the target is fixed: the iterates are only kept, and scored in the same order
  // after the solve if it did not converge (scoreKeptIterates), which picks the same iterate
  // without a constraint evaluation per iteration.
  // The iterate is in scratch_x_ (currentIterate).
  void recordIfBest(Index iter) {
    if (!provider_) {
      kept_x_.insert(kept_x_.end(), scratch_x_.begin(), scratch_x_.end());
      kept_iteration_.push_back(iter);
      return;
    }
    consider(iter, scratch_x_);
  }
  void consider(Index iter, const std::vector<double>& x) {
    const double v = score(x.data());
    if (std::isfinite(v) && v < best_violation) {
      best_violation = v;
      best_x = x;
      best_iteration = iter;
    }
  }
  std::vector<double> scratch_x_, kept_x_, x_scaling_;
  std::vector<Index> kept_iteration_;

 public:
  void scoreKeptIterates() {
    const size_t n = static_cast<size_t>(problem_.numVariables());
    for (size_t k = 0; k < kept_iteration_.size(); ++k) {
      scratch_x_.assign(kept_x_.begin() + static_cast<std::ptrdiff_t>(k * n),
                        kept_x_.begin() + static_cast<std::ptrdiff_t>((k + 1) * n));
      consider(kept_iteration_[k], scratch_x_);
    }
    kept_x_.clear();
    kept_iteration_.clear();
  }

 private:

 public:
  // The measure the best iterate is chosen by (see SolverOptions::best_iterate_default_limit).
  double score(const double* x) const {
    if (options_.best_iterate_default_limit > 0.0)
      return problem_.relativeViolation(x, options_.best_iterate_group_limits, options_.best_iterate_default_limit);
    return problem_.maxViolation(x);
  }

 private:
  TrajectoryProblem& problem_;
  const std::vector<double>& x0_;
  const SolverOptions& options_;
  InitialStateProvider* provider_;
  const PrimalDual* duals_;
  SolverStats* stats_;
  PrimalDual* out_;
};

const char* statusName(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "solve_succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "solved_to_acceptable_level";
    case Ipopt::Infeasible_Problem_Detected: return "infeasible_problem_detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "search_direction_too_small";
    case Ipopt::Diverging_Iterates: return "diverging_iterates";
    case Ipopt::User_Requested_Stop: return "user_requested_stop (wall time)";
    case Ipopt::Feasible_Point_Found: return "feasible_point_found";
    case Ipopt::Maximum_Iterations_Exceeded: return "maximum_iterations_exceeded";
    case Ipopt::Restoration_Failed: return "restoration_failed";
    case Ipopt::Error_In_Step_Computation: return "error_in_step_computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "maximum_cputime_exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "not_enough_degrees_of_freedom";
    case Ipopt::Invalid_Problem_Definition: return "invalid_problem_definition";
    case Ipopt::Invalid_Option: return "invalid_option";
    case Ipopt::Invalid_Number_Detected: return "invalid_number_detected";
    default: return "ipopt_error";
  }
}

// Sets the option by its registered type. Throws std::invalid_argument for an unknown name, a
// value that is not of the option's type, or one Ipopt refuses (out of range, not among its
// choices): Ipopt would otherwise go on with its default and the caller never know.
void setOption(Ipopt::IpoptApplication& app, const std::string& name, const std::string& value) {
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> reg = app.RegOptions()->GetOption(name);
  if (!Ipopt::IsValid(reg)) throw std::invalid_argument("solve: Ipopt has no option named '" + name + "'");
  char* end = nullptr;
  bool accepted = false;
  if (reg->Type() == Ipopt::OT_Integer) {
    const long iv = std::strtol(value.c_str(), &end, 10);
    accepted = !value.empty() && end && *end == '\0' && app.Options()->SetIntegerValue(name, static_cast<Index>(iv));
  } else if (reg->Type() == Ipopt::OT_Number) {
    const double dv = std::strtod(value.c_str(), &end);
    accepted = !value.empty() && end && *end == '\0' && app.Options()->SetNumericValue(name, dv);
  } else {
    accepted = app.Options()->SetStringValue(name, value);
  }
  if (!accepted) throw std::invalid_argument("solve: Ipopt refuses " + name + "=" + value + " (not of its type or out of its range)");
}

// Hands stride_kkt_ldl to Ipopt's HSL loader (once per process): Ipopt then finds the MA27
// entry points there. Empty string on success, else why not.
std::string loadKktLdl() {
  static std::once_flag once;
  static std::string error;
  std::call_once(once, [] {
    if (LSL_isMA27available()) return;
    Dl_info info{};
    if (dladdr(reinterpret_cast<void*>(&stride_kkt_ldl_marker), &info) == 0 || info.dli_fname == nullptr) {
      error = "cannot find the file of libstride_kkt_ldl";
      return;
    }
    char msg[512] = {0};
    if (LSL_loadHSL(info.dli_fname, msg, static_cast<int>(sizeof msg)) != 0 || !LSL_isMA27available())
      error = std::string("Ipopt's loader refused ") + info.dli_fname + ": " + msg;
  });
  return error;
}

}  // namespace

SolverOptions coldStartOptions() {
  SolverOptions o;
  o.min_refinement_steps = 0;
  o.ipopt_options = {{"limited_memory_aug_solver", "extended"}, {"fast_step_computation", "yes"}};
  return o;
}

SolveResult solve(TrajectoryProblem& problem, const std::vector<double>& x0, const SolverOptions& options,
                  InitialStateProvider* provider, const PrimalDual* duals) {
  if (static_cast<int>(x0.size()) != problem.numVariables())
    throw std::invalid_argument("solve: guess has " + std::to_string(x0.size()) + " values, the problem " +
                                std::to_string(problem.numVariables()));
  for (size_t i = 0; i < x0.size(); ++i)
    if (!std::isfinite(x0[i]))
      throw std::invalid_argument("solve: guess value " + problem.layout()->variableName(static_cast<int>(i)) +
                                  " is not finite");
  if (!(options.force_variable_scale >= 0.0) || !std::isfinite(options.force_variable_scale))
    throw std::invalid_argument("solve: force_variable_scale must be finite and >= 0 (0: off), not " +
                                std::to_string(options.force_variable_scale));
  if (!(options.hessian_damping >= 0.0) || !std::isfinite(options.hessian_damping))
    throw std::invalid_argument("solve: hessian_damping must be finite and >= 0 (0: off), not " +
                                std::to_string(options.hessian_damping));
  if (options.hessian_damping > 0.0 && !options.exact_hessian)
    throw std::invalid_argument("solve: hessian_damping needs exact_hessian (Ipopt's quasi-Newton has no Hessian to damp)");
  SolveResult result;
  const auto t0 = Clock::now();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->RethrowNonIpoptException(false);
  auto& opt = *app->Options();
  opt.SetIntegerValue("print_level", options.print_level);
  opt.SetStringValue("print_timing_statistics", "no");
  opt.SetStringValue("sb", "yes");  // no banner
  result.stats.linear_solver = "mumps";
  if (options.linear_solver == "ldl") {
    const std::string why = loadKktLdl();
    if (why.empty()) {
      // Our LDL^T answers to Ipopt's MA27 interface; MC19 scaling is not there (and not needed).
      opt.SetStringValue("linear_solver", "ma27");
      opt.SetStringValue("linear_system_scaling", "none");
      result.stats.linear_solver = "ldl";
    } else {
      result.stats.linear_solver = "mumps (ldl unavailable: " + why + ")";
      opt.SetStringValue("linear_solver", "mumps");
    }
  } else if (options.linear_solver == "mumps") {
    opt.SetStringValue("linear_solver", "mumps");
  } else {
    throw std::invalid_argument("solve: linear_solver must be \"ldl\" or \"mumps\", not \"" + options.linear_solver + "\"");
  }
  opt.SetStringValue("hessian_approximation", options.exact_hessian ? "exact" : "limited-memory");
  opt.SetIntegerValue("limited_memory_max_history", options.limited_memory_max_history);
  opt.SetIntegerValue("max_iter", options.max_iterations);
  opt.SetNumericValue("tol", options.tolerance);
  opt.SetNumericValue("constr_viol_tol", options.constraint_tolerance);
  opt.SetNumericValue("dual_inf_tol", options.dual_tolerance);
  opt.SetNumericValue("acceptable_constr_viol_tol", options.constraint_tolerance);
  opt.SetStringValue("jacobian_approximation", "exact");
  opt.SetIntegerValue("min_refinement_steps", options.min_refinement_steps);
  if (options.force_variable_scale > 0.0) opt.SetStringValue("nlp_scaling_method", "user-scaling");
  const bool have_duals = duals && duals->z_lower.size() == x0.size() && duals->z_upper.size() == x0.size() &&
                          static_cast<int>(duals->lambda.size()) == problem.numConstraints();
  if (options.warm_start) {
    // Ipopt's warm_start_init_point asks for duals too; with a primal guess alone, start from it
    // with small bound pushes and a small barrier parameter instead.
    opt.SetStringValue("warm_start_init_point", have_duals ? "yes" : "no");
    opt.SetNumericValue("bound_push", 1e-6);
    opt.SetNumericValue("bound_frac", 1e-6);
    opt.SetNumericValue("warm_start_bound_push", 1e-6);
    opt.SetNumericValue("warm_start_mult_bound_push", 1e-6);
    opt.SetNumericValue("warm_start_bound_frac", 1e-6);
    opt.SetNumericValue("warm_start_slack_bound_frac", 1e-6);
    opt.SetNumericValue("warm_start_slack_bound_push", 1e-6);
    opt.SetNumericValue("mu_init", options.warm_start_mu);
  }
  for (const auto& [k, v] : options.ipopt_options) {
    setOption(*app, k, v);
    if (k == "linear_solver") result.stats.linear_solver = v == "ma27" && loadKktLdl().empty() ? "ldl" : v;
  }
  Ipopt::ApplicationReturnStatus st = app->Initialize();
  if (st != Ipopt::Solve_Succeeded) {
    result.stats.ipopt_status = static_cast<int>(st);
    result.stats.status = std::string("ipopt initialize failed: ") + statusName(st);
    result.point.x = x0;
    result.solution = Solution(problem.layout(), x0);
    result.stats.final_inf_pr = problem.maxViolation(x0.data(), &result.stats.worst_group);
    return result;
  }
  Ipopt::SmartPtr<Tnlp> nlp = new Tnlp(problem, x0, options, provider, duals, &result.stats, &result.point);
  const auto t1 = Clock::now();
  nlp->t_start = t1;
  const double cpu0 = threadCpuMs();
  st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));
  result.stats.solve_cpu_ms = threadCpuMs() - cpu0;
  result.stats.solve_ms = msSince(t1);
  result.stats.total_ms = msSince(t0);
  result.stats.ipopt_status = static_cast<int>(st);
  result.stats.status = statusName(st);
  result.stats.iterations = Ipopt::IsValid(app->Statistics()) ? app->Statistics()->IterationCount()
                                              : static_cast<int>(result.stats.per_iteration.size());
  if (result.point.x.size() != x0.size()) result.point.x = x0;  // no finalize (early error)
  result.stats.final_inf_pr = problem.maxViolation(result.point.x.data(), &result.stats.worst_group);
  result.stats.returned_iteration = result.stats.iterations;
  const bool ok = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level ||
                  st == Ipopt::Feasible_Point_Found;
  result.stats.converged = ok && result.stats.final_inf_pr <= options.constraint_tolerance;
  if (!result.stats.converged && options.return_best_iterate) nlp->scoreKeptIterates();
  if (!result.stats.converged && options.return_best_iterate && nlp->best_iteration >= 0 &&
      nlp->best_violation < nlp->score(result.point.x.data())) {
    // An earlier iterate was more feasible than the last one: return it (the status stays
    // Ipopt's, converged stays false). Its multipliers are not at hand, so the point carries no
    // duals (a warm start from it is primal only).
    result.point.x = nlp->best_x;
    result.point.z_lower.clear();
    result.point.z_upper.clear();
    result.point.lambda.clear();
    result.stats.returned_iteration = nlp->best_iteration;
    result.stats.final_inf_pr = problem.maxViolation(result.point.x.data(), &result.stats.worst_group);
  }
  result.stats.final_cost = problem.cost(result.point.x.data());
  result.solution = Solution(problem.layout(), result.point.x);
  return result;
}

}  // namespace stride::planner
