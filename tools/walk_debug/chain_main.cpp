// stride_mpc_chain: the receding-horizon loop under perfect tracking (no simulator), to measure
// how well N refinement iterations from the heuristic guess do (the paper's Fig. 6 setting).
// The chain itself advances on fully converged plans (so every solver setting is compared on
// the same tasks); at each cycle the N-iteration refinement under test is solved on the side
// and its final violation, cost and time printed, then a JSON summary line.
//
// usage: stride_mpc_chain [--cycles K] [--max-iter N] [--period S] [--goal X] [--exact-hessian]
//                         [--warm-mu MU] [--cold] [--reuse-duals] [--ipopt name=value]...
// The refinement starts from the MPC's settings (mpc::refinementSolverOptions); --cold drops them
// (Ipopt's defaults).
#include <stride/init/naive_guess.hpp>
#include <stride/mpc/mpc_controller.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/runtime/timing_recorder.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

using namespace stride;

namespace {

std::shared_ptr<mpc::MpcPlan> planOf(const planner::TrajectoryProblem& problem, const planner::SolveResult& r, double t0,
                                     int64_t k) {
  auto p = std::make_shared<mpc::MpcPlan>();
  p->t0 = t0;
  p->cycle = k;
  p->solution = r.solution;
  p->touchdown_speed = mpc::touchdownSpeeds(r.solution);
  p->start_feet = problem.task().feet;
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  int cycles = 12, max_iter = 10;
  double period = 0.1, goal_x = 3.0, accept = 5e-2;
  planner::SolverOptions test = mpc::refinementSolverOptions();
  bool reuse_duals = false;
  int stale = 0;  // the refinement under test starts from the plan this many cycles older (fallbacks)
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--cycles") cycles = std::stoi(next());
    else if (a == "--max-iter") max_iter = std::stoi(next());
    else if (a == "--period") period = std::stod(next());
    else if (a == "--goal") goal_x = std::stod(next());
    else if (a == "--accept") accept = std::stod(next());
    else if (a == "--exact-hessian") test.exact_hessian = true;
    else if (a == "--reuse-duals") reuse_duals = true;
    else if (a == "--cold") test = planner::SolverOptions{};
    else if (a == "--stale") stale = std::stoi(next());
    else if (a == "--warm-mu") {
      test.warm_start = true;
      test.warm_start_mu = std::stod(next());
    } else if (a == "--ipopt") {
      const std::string kv = next();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::cerr << "--ipopt needs name=value\n";
        return 2;
      }
      test.ipopt_options.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    } else {
      std::cerr << "stride_mpc_chain: unknown option '" << a << "'\n";
      return 2;
    }
  }
  test.max_iterations = max_iter;
  const robot::RobotDescription robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  const planner::PlannerModel model = planner::makePlannerModel(robot);
  planner::PlannerParams params;
  params.w_base_height = 10.0;  // the walking stack's weights
  params.w_base_attitude = 10.0;
  const terrain::TerrainPtr flat = std::make_shared<terrain::FlatTerrain>(0.0);
  const mpc::GaitConfig gait;
  mpc::SegmentLimits limits;
  limits.max_distance = 0.25 * gait.horizon;
  planner::SolverOptions converge;
  converge.max_iterations = 300;

  const planner::Task start = planner::standingTask(model, flat, 0.0, 0.0, 0.0);
  mpc::Measurement m;
  m.t = 0.0;
  m.com = start.start;
  for (size_t i = 0; i < 4; ++i) {
    m.foot[i] = start.feet[i].position;
    m.contact[i] = true;
  }
  const mpc::UserGoal user{goal_x, 0.0, 0.0};
  bool clamped = false;
  planner::Task task = mpc::nextTask(nullptr, 0.0, m, m.com, mpc::segmentGoal(m.com, user, limits, &clamped), flat, gait,
                                     model, params);
  auto problem = std::make_unique<planner::TrajectoryProblem>(model, params, task);
  planner::SolveResult r = planner::solve(*problem, init::naiveGuess(*problem), converge);
  if (!r.stats.converged) {
    std::cerr << "stride_mpc_chain: the first plan did not converge (" << r.stats.status << ")\n";
    return 1;
  }
  auto plan = planOf(*problem, r, 0.0, 0);
  std::vector<std::shared_ptr<mpc::MpcPlan>> history{plan};
  planner::PrimalDual duals = r.point;
  int accepted = 0;
  std::vector<double> viol, ms, guess;
  for (int k = 1; k <= cycles; ++k) {
    const double t_next = k * period;
    const mpc::Measurement now = mpc::measurementOnPlan(*plan, t_next - 0.5 * period);
    const mpc::MpcPlan* base = history[history.size() - 1 - std::min<size_t>(history.size() - 1, static_cast<size_t>(stale))].get();
    if (stale > 0) {
      // As after fallbacks: the older plan predicts and seeds this cycle's refinement.
      const planner::BaseState pred_old = mpc::predictBase(*base, t_next, now, mpc::PredictionGains{});
      const planner::Task task_old = mpc::nextTask(base, t_next, now, pred_old, mpc::segmentGoal(pred_old, user, limits, &clamped),
                                                   flat, gait, model, params);
      planner::TrajectoryProblem p_old(model, params, task_old);
      const std::vector<double> x_old = mpc::heuristicGuess(p_old, base, t_next);
      std::string go;
      const double vo = p_old.maxViolation(x_old.data(), &go);
      const planner::SolveResult ts = planner::solve(p_old, x_old, test);
      std::printf("cycle %2d stale %d: guess %.3g (%s) -> %.3g (%s)\n", k, stale, vo, go.c_str(), ts.stats.final_inf_pr,
                  ts.stats.worst_group.c_str());
    }
    const planner::BaseState predicted = mpc::predictBase(*plan, t_next, now, mpc::PredictionGains{});
    const planner::Goal g = mpc::segmentGoal(predicted, user, limits, &clamped);
    task = mpc::nextTask(plan.get(), t_next, now, predicted, g, flat, gait, model, params);
    problem = std::make_unique<planner::TrajectoryProblem>(model, params, task);
    const std::vector<double> x0 = mpc::heuristicGuess(*problem, plan.get(), t_next);
    std::string gg, fg;
    double v0 = 0.0;
    gg = problem->describeWorstViolation(x0.data(), &v0);
    const planner::SolveResult t = planner::solve(*problem, x0, test, nullptr, reuse_duals ? &duals : nullptr);
    problem->maxViolation(t.point.x.data(), &fg);
    const bool ok = t.stats.final_inf_pr <= accept;
    accepted += ok;
    viol.push_back(t.stats.final_inf_pr);
    ms.push_back(t.stats.solve_ms);
    guess.push_back(v0);
    std::printf("cycle %2d: guess %.3g (%s) -> %d it %.3g (%s) %s, %.0f ms; inf_pr per iteration:", k, v0, gg.c_str(),
                t.stats.iterations, t.stats.final_inf_pr, fg.c_str(), ok ? "ok" : "REJECT", t.stats.solve_ms);
    for (const auto& it : t.stats.per_iteration) std::printf(" %.2g", it.inf_pr);
    std::printf("\n");
    // Advance the chain on a converged plan, from the same guess (else on the refinement, if usable).
    r = planner::solve(*problem, x0, converge);
    if (!r.stats.converged && ok) r = t;
    if (!r.stats.converged && !ok) {
      std::cerr << "stride_mpc_chain: the chain stops at cycle " << k << ": no convergence in " << converge.max_iterations
                << " iterations (" << r.stats.status << ")\n";
      break;
    }
    plan = planOf(*problem, r, t_next, k);
    history.push_back(plan);
    duals = r.point;
  }
  const runtime::Summary3 v = runtime::summarize(viol), t = runtime::summarize(ms), g0 = runtime::summarize(guess);
  nlohmann::json j;
  j["measured"] = "perfect-tracking receding-horizon chain: N-iteration refinements from the heuristic guess";
  j["cycles"] = static_cast<int>(viol.size());
  j["max_iterations"] = max_iter;
  j["accepted"] = accepted;
  j["accept_max_violation"] = accept;
  j["guess_violation"] = {{"p50", g0.p50}, {"max", g0.max}};
  j["final_violation"] = {{"p50", v.p50}, {"max", v.max}};
  j["solve_ms"] = {{"p50", t.p50}, {"max", t.max}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}
