// stride_bench planner [--case NAME] [--runs N] [--max-iter N] [--lbfgs|--exact-hessian] [--hessian-damping RHO]
//                      [--linear-solver ldl|mumps] [--param name=value]... [--ipopt name=value]...
//                      [--cases-dir DIR] [--mpc-defaults] [--fresh-kkt-analysis] [--cubic-guess] --json
// Solves each benchmark task from its naive guess N times (a fresh Ipopt application every
// solve, planner::coldStartOptions(), or SolverOptions{} as the MPC uses with --mpc-defaults) and prints one JSON object per case: wall-time statistics, problem size, iterations,
// convergence, final cost and primal infeasibility, and physics checks at 10x the constraint rate.
// The KKT solver keeps its symbolic analysis per pattern within the process (kkt_ldl.hpp), as the
// MPC's cycles use it: runs after the first of a case reuse it. first_run_ms is the first run's
// time (analysis included); --fresh-kkt-analysis clears the cache before every run.
#include "bench.hpp"

#include <stride/init/naive_guess.hpp>
#include <stride/planner/kkt_ldl.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/planner/solver.hpp>
#include <stride/tools/task_file.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

namespace stride::bench {

namespace {
double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0.0;
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}
}  // namespace

int runPlanner(int argc, char** argv) {
  std::vector<std::string> cases;
  int runs = 5, max_iter = -1;
  bool json = false;
  planner::PlannerParams params;
  planner::SolverOptions base_opt = planner::coldStartOptions();
  bool mpc_defaults = false;
  bool fresh_kkt_analysis = false;
  init::NaiveGuessOptions guess_opt;
  std::vector<std::pair<std::string, std::string>> user_ipopt;  // applied after the preset's
  std::string dir = std::string(STRIDE_BENCH_CASES_DIR);
  try {
    for (int i = 0; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      auto kv = [&](const std::string& s) {
        const auto eq = s.find('=');
        if (eq == std::string::npos) throw std::invalid_argument(a + " needs name=value");
        return std::make_pair(s.substr(0, eq), s.substr(eq + 1));
      };
      if (a == "--case") cases.push_back(next());
      else if (a == "--runs") runs = std::stoi(next());
      else if (a == "--max-iter") max_iter = std::stoi(next());
      else if (a == "--json") json = true;
      else if (a == "--lbfgs") base_opt.exact_hessian = false;
      else if (a == "--exact-hessian") base_opt.exact_hessian = true;
      else if (a == "--hessian-damping") base_opt.hessian_damping = std::stod(next());
      else if (a == "--cases-dir") dir = next();
      else if (a == "--mpc-defaults") mpc_defaults = true;
      else if (a == "--fresh-kkt-analysis") fresh_kkt_analysis = true;
      else if (a == "--cubic-guess") guess_opt.base_profile = init::NaiveGuessOptions::BaseProfile::kCubic;
      else if (a == "--linear-solver") base_opt.linear_solver = next();
      else if (a == "--param") {
        const auto p = kv(next());
        planner::setParam(params, p.first, std::stod(p.second));
      } else if (a == "--ipopt") user_ipopt.push_back(kv(next()));
      else throw std::invalid_argument("unknown option " + a);
    }
    if (runs < 1) throw std::invalid_argument("--runs must be >= 1");
    if (mpc_defaults) {  // keep what the other flags chose
      planner::SolverOptions d;
      d.exact_hessian = base_opt.exact_hessian;
      d.linear_solver = base_opt.linear_solver;
      d.hessian_damping = base_opt.hessian_damping;
      base_opt = d;
    }
    base_opt.ipopt_options.insert(base_opt.ipopt_options.end(), user_ipopt.begin(), user_ipopt.end());
  } catch (const std::exception& e) {
    std::cerr << "stride_bench planner: " << e.what() << "\n";
    return 2;
  }
  if (!json) std::cerr << "stride_bench planner: printing JSON lines (--json is the only format)\n";
  if (cases.empty())
    for (const char* c : {"trot_1.2s_flat", "trot_1.0s_flat", "walk_3.0s_flat", "trot_2.4s_step_0.2m", "trot_midswing_flat",
                          "trot_step_up_box"})
      cases.push_back(c);

  const auto robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const planner::PlannerModel model = planner::makePlannerModel(robot);
  int failures = 0;
  for (const auto& name : cases) {
    nlohmann::json out;
    out["name"] = name;
    try {
      const std::string path = dir + "/" + name + ".yaml";
      if (!std::filesystem::exists(path)) throw std::invalid_argument("no case file " + path);
      const tools::TaskFile tf = tools::loadTaskFile(path, model);
      std::vector<double> wall, cpu, per_iter;
      planner::SolveResult last;
      int vars = 0, cons = 0, nnz = 0;
      for (int r = 0; r < runs; ++r) {
        // Problem construction and the guess are part of a planning cycle: timed separately.
        const auto t0 = std::chrono::steady_clock::now();
        planner::TrajectoryProblem problem(model, params, tf.task);
        const std::vector<double> guess = init::naiveGuess(problem, guess_opt);
        const double setup_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        planner::SolverOptions opt = base_opt;
        if (fresh_kkt_analysis) stride_kkt_ldl_clear_cache();
        opt.max_iterations = max_iter >= 0 ? max_iter : tf.max_iterations;
        last = planner::solve(problem, guess, opt);
        wall.push_back(last.stats.total_ms);
        cpu.push_back(last.stats.solve_cpu_ms);
        per_iter.push_back(last.stats.solve_ms / std::max(1, last.stats.iterations));
        vars = problem.numVariables();
        cons = problem.numConstraints();
        nnz = problem.jacobianNonZeros();
        out["setup_ms"] = setup_ms;
        if (r == 0) out["guess_worst_violation"] = problem.describeWorstViolation(guess.data());
      }
      const planner::PhysicsReport ph = planner::checkPhysics(last.solution, params.dt_dynamics / 10.0);
      const planner::PlannerParams& P = params;
      int durations_moved = 0;
      for (int i = 0; i < planner::kNumFeet; ++i) {
        const auto s = last.solution.schedule(i);
        const auto& f = last.solution.layout().feet[i];
        if (std::abs((s.lift_off - s.window_start) - f.nominal_stance1) > 1e-3 ||
            std::abs((s.touchdown - s.lift_off) - f.nominal_swing) > 1e-3)
          ++durations_moved;
      }
      out["runs"] = runs;
      out["median_ms"] = percentile(wall, 0.5);
      out["p99_ms"] = percentile(wall, 0.99);
      out["max_ms"] = *std::max_element(wall.begin(), wall.end());
      out["first_run_ms"] = wall.front();
      out["fresh_kkt_analysis"] = fresh_kkt_analysis;
      out["median_cpu_ms"] = percentile(cpu, 0.5);
      out["median_ms_per_iteration"] = percentile(per_iter, 0.5);
      out["variables"] = vars;
      out["constraints"] = cons;
      out["jacobian_nonzeros"] = nnz;
      out["iterations"] = last.stats.iterations;
      out["converged"] = last.stats.converged;
      out["status"] = last.stats.status;
      out["final_cost"] = last.stats.final_cost;
      out["final_inf_pr"] = last.stats.final_inf_pr;
      out["durations_optimized"] = true;
      out["feet_with_durations_moved"] = durations_moved;
      out["hessian"] = base_opt.exact_hessian ? "exact" : "limited-memory";
      out["hessian_damping"] = base_opt.hessian_damping;
      out["linear_solver"] = last.stats.linear_solver;
      out["guess"] = guess_opt.base_profile == init::NaiveGuessOptions::BaseProfile::kCubic ? "cubic" : "linear";
      out["solver_options"] = mpc_defaults ? "SolverOptions{} (MPC)" : "coldStartOptions()";
      out["min_refinement_steps"] = base_opt.min_refinement_steps;
      nlohmann::json ipopt_opts = nlohmann::json::object();
      for (const auto& [k, v] : base_opt.ipopt_options) ipopt_opts[k] = v;
      out["ipopt_options"] = ipopt_opts;
      out["dt_dynamics"] = P.dt_dynamics;
      out["physics_dt"] = P.dt_dynamics / 10.0;
      out["max_linear_residual_n"] = ph.max_linear_residual;
      out["rms_linear_residual_n"] = ph.rms_linear_residual;
      out["max_angular_residual_nm"] = ph.max_angular_residual;
      out["max_friction_violation_n"] = ph.max_friction_violation;
      out["max_stance_slip_m"] = ph.max_stance_slip;
      out["max_stance_height_error_m"] = ph.max_stance_height_error;
      out["max_swing_force_n"] = ph.max_swing_force;
      out["max_swing_penetration_m"] = ph.max_swing_penetration;
      out["max_range_of_motion"] = ph.max_range_of_motion;
      if (!last.stats.converged) ++failures;
    } catch (const std::exception& e) {
      out["error"] = e.what();
      out["converged"] = false;
      ++failures;
    }
    std::cout << out.dump() << std::endl;
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace stride::bench
