// stride_plan: solves one planning task from a YAML/JSON file, writes the solution as JSON and a
// PNG plot (base, feet, forces, contact schedule).
//
//   stride_plan TASK.yaml [--out PLAN.json] [--png PLAN.png] [--max-iter N] [--print-level N]
//               [--no-plot] [--report-rows] [--lbfgs|--exact-hessian] [--linear-solver ldl|mumps]
//               [--param name=value]...
//               [--ipopt name=value]...
#include <stride/init/naive_guess.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/planner/solver.hpp>
#include <stride/tools/task_file.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

using namespace stride;
using nlohmann::json;

namespace {

json vec(const planner::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

int usage(const char* msg) {
  std::cerr << "stride_plan: " << msg << "\n"
            << "usage: stride_plan TASK.yaml [--out PLAN.json] [--png PLAN.png] [--max-iter N] [--print-level N]"
               " [--no-plot] [--report-rows] [--lbfgs|--exact-hessian] [--linear-solver ldl|mumps] [--param name=value]..."
               " [--ipopt name=value]...\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string task_path, out_path, png_path;
  int max_iter = -1, print_level = 0;
  bool plot = true, report_rows = false, exact_hessian = false, cost_hessian = false;
  std::string linear_solver = "ldl";
  planner::PlannerParams params;
  init::NaiveGuessOptions guess_opt;
  std::vector<std::pair<std::string, std::string>> ipopt_options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--out") out_path = next();
      else if (a == "--png") png_path = next();
      else if (a == "--max-iter") max_iter = std::stoi(next());
      else if (a == "--print-level") print_level = std::stoi(next());
      else if (a == "--no-plot") plot = false;
      else if (a == "--lbfgs") exact_hessian = false;
      else if (a == "--cubic-guess") guess_opt.base_profile = init::NaiveGuessOptions::BaseProfile::kCubic;
      else if (a == "--exact-hessian") exact_hessian = true;
      else if (a == "--cost-hessian") exact_hessian = cost_hessian = true;
      else if (a == "--param") {
        const std::string kv = next();
        const auto eq = kv.find('=');
        if (eq == std::string::npos) return usage("--param needs name=value");
        planner::setParam(params, kv.substr(0, eq), std::stod(kv.substr(eq + 1)));
      }
      else if (a == "--report-rows") report_rows = true;
      else if (a == "--linear-solver") linear_solver = next();
      else if (a == "--ipopt") {
        const std::string kv = next();
        const auto eq = kv.find('=');
        if (eq == std::string::npos) return usage("--ipopt needs name=value");
        ipopt_options.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
      }
      else if (!a.empty() && a[0] == '-') return usage(("unknown option " + a).c_str());
      else if (task_path.empty()) task_path = a;
      else return usage("more than one task file");
    } catch (const std::exception& e) {
      return usage(e.what());
    }
  }
  if (task_path.empty()) return usage("no task file");
  try {
    const auto robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
    const planner::PlannerModel model = planner::makePlannerModel(robot);
    const tools::TaskFile tf = tools::loadTaskFile(task_path, model);
    if (out_path.empty()) out_path = tf.name + ".plan.json";
    if (png_path.empty()) png_path = tf.name + ".plan.png";
    planner::TrajectoryProblem problem(model, params, tf.task);
    const std::vector<double> guess = init::naiveGuess(problem, guess_opt);
    planner::SolverOptions opt;
    opt.max_iterations = max_iter >= 0 ? max_iter : tf.max_iterations;
    opt.print_level = print_level;
    opt.ipopt_options = ipopt_options;
    opt.exact_hessian = exact_hessian;
    opt.objective_only_hessian = cost_hessian;
    opt.linear_solver = linear_solver;
    const planner::SolveResult r = planner::solve(problem, guess, opt);
    if (report_rows) {
      std::vector<double> g(problem.numConstraints()), lo(g.size()), hi(g.size());
      problem.constraintBounds(lo.data(), hi.data());
      for (const auto* x : {&guess, &r.point.x}) {
        problem.constraints(x->data(), g.data());
        std::cerr << (x == &guess ? "guess" : "solution") << " violations per group:\n";
        for (const auto& gr : problem.rowGroups()) {
          double worst = 0;
          int wr = -1;
          for (int k = gr.begin; k < gr.begin + gr.count; ++k) {
            const double v = std::max({lo[k] - g[k], g[k] - hi[k], 0.0});
            if (v > worst) worst = v, wr = k;
          }
          std::cerr << "  " << gr.name << " (" << gr.count << " rows): " << worst << " at row " << wr << "\n";
        }
      }
    }
    const planner::PhysicsReport phys = planner::checkPhysics(r.solution, params.dt_dynamics / 10);

    json j;
    j["name"] = tf.name;
    j["status"] = r.stats.status;
    j["linear_solver"] = r.stats.linear_solver;
    j["converged"] = r.stats.converged;
    j["iterations"] = r.stats.iterations;
    j["solve_ms"] = r.stats.solve_ms;
    j["solve_cpu_ms"] = r.stats.solve_cpu_ms;
    j["final_cost"] = r.stats.final_cost;
    j["final_inf_pr"] = r.stats.final_inf_pr;
    j["worst_constraint_group"] = r.stats.worst_group;
    j["variables"] = problem.numVariables();
    j["constraints"] = problem.numConstraints();
    j["jacobian_nonzeros"] = problem.jacobianNonZeros();
    j["horizon_s"] = r.solution.horizon();
    j["physics"] = {{"max_linear_residual_n", phys.max_linear_residual},
                    {"max_angular_residual_nm", phys.max_angular_residual},
                    {"rms_linear_residual_n", phys.rms_linear_residual},
                    {"rms_angular_residual_nm", phys.rms_angular_residual},
                    {"max_friction_violation_n", phys.max_friction_violation},
                    {"max_stance_slip_m", phys.max_stance_slip},
                    {"max_stance_height_error_m", phys.max_stance_height_error},
                    {"max_swing_force_n", phys.max_swing_force},
                    {"max_swing_penetration_m", phys.max_swing_penetration},
                    {"max_range_of_motion", phys.max_range_of_motion}};
    json iters = json::array();
    for (const auto& it : r.stats.per_iteration)
      iters.push_back({{"iter", it.iteration}, {"cost", it.cost}, {"inf_pr", it.inf_pr}, {"inf_du", it.inf_du},
                       {"wall_ms", it.wall_ms}});
    j["per_iteration"] = iters;
    json feet = json::array();
    for (int i = 0; i < planner::kNumFeet; ++i) {
      const auto s = r.solution.schedule(i);
      feet.push_back({{"leg", std::string(robot::kLegNames[i])},
                      {"starts_in_swing", s.starts_in_swing},
                      {"window_start", s.window_start},
                      {"lift_off", s.lift_off},
                      {"touchdown", s.touchdown},
                      {"stance1", vec(s.stance1)},
                      {"stance2", vec(s.stance2)}});
    }
    j["schedule"] = feet;
    json samples = json::array();
    const double dt = 0.01;
    for (int k = 0; k * dt <= r.solution.horizon() + 1e-9; ++k) {
      const auto s = r.solution.sample(k * dt);
      json fp = json::array(), ff = json::array(), fc = json::array();
      for (int i = 0; i < planner::kNumFeet; ++i) {
        fp.push_back(vec(s.foot_position[i]));
        ff.push_back(vec(s.foot_force[i]));
        fc.push_back(s.contact[i]);
      }
      samples.push_back({{"t", s.t},
                         {"base_position", vec(s.base_position)},
                         {"base_euler", vec(s.base_euler)},
                         {"base_linear_velocity", vec(s.base_linear_velocity)},
                         {"base_angular_velocity", vec(s.base_angular_velocity)},
                         {"foot_position", fp},
                         {"foot_force", ff},
                         {"contact", fc}});
    }
    j["samples"] = samples;
    j["variables_raw"] = r.point.x;
    std::ofstream(out_path) << j.dump(1) << "\n";
    json summary = j;
    summary.erase("samples");
    summary.erase("variables_raw");
    summary.erase("per_iteration");
    std::cout << summary.dump() << std::endl;
    if (plot) {
      const std::string cmd = std::string("/usr/bin/python3 ") + STRIDE_PLOT_SCRIPT + " '" + out_path + "' '" +
                              png_path + "'";
      if (std::system(cmd.c_str()) != 0) std::cerr << "stride_plan: plotting failed (" << cmd << ")\n";
    }
    return r.stats.converged ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "stride_plan: " << e.what() << "\n";
    return 2;
  }
}
