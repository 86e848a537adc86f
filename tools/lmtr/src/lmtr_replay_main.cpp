// stride_lmtr_replay: the runtime's MPC loop without physics (the paper's numerical trials,
// Sec. IV: "the replanner receives the task that would be seen if the previous plan were followed
// nominally for the duration of one replanning cycle"). Each cycle k plans the segment starting
// at t_next = (k + 1) / rate from a measurement taken at t_k = k / rate on the previous plan
// (tracked exactly), through the same mpc::MpcController the runtime uses, with the LMTR or the
// heuristic initializer. Prints per cycle the guess's violation per constraint group and the
// refined plan's; the last line is a JSON summary.
//
// usage: stride_lmtr_replay [--model FILE] [--init lmtr|heuristic] [--rate HZ] [--max-iter N]
//                           [--cycles N] [--goal X] [--speed V] [--gamma D] [--quiet]
//                           [--no-keep] [--no-reuse] [--c2] [--no-force-fit]   (LmtrCycleOptions)
//                           [--param NAME=VALUE]...   (PlannerParams, e.g. leg_reach=0.85 as the
//                                                     runtime's lmtr preset)
// The default model is the runtime's flat one, models/lmtr_flat_v2.lmtr.

#include <stride/lmtr/mpc_adapter.hpp>
#include <stride/mpc/mpc_controller.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

using namespace stride;

namespace {

std::string groupViolations(const planner::TrajectoryProblem& p, const std::vector<double>& x, double* worst_all) {
  std::vector<double> g(static_cast<std::size_t>(p.numConstraints())), lo(g.size()), hi(g.size());
  p.constraints(x.data(), g.data());
  p.constraintBounds(lo.data(), hi.data());
  std::string out;
  *worst_all = 0.0;
  for (const auto& grp : p.rowGroups()) {
    double worst = 0.0;
    int at = 0;
    for (int r = grp.begin; r < grp.begin + grp.count; ++r) {
      const auto u = static_cast<std::size_t>(r);
      const double w = std::max(lo[u] - g[u], g[u] - hi[u]);
      if (w > worst) worst = w, at = r - grp.begin;
    }
    *worst_all = std::max(*worst_all, worst);
    if (worst < 1e-6) continue;
    char buf[96];
    std::snprintf(buf, sizeof(buf), " %s=%.3g@%d", grp.name.c_str(), worst, at);
    out += buf;
  }
  return out;
}

// Records the guess of each cycle for the diagnostics (wraps the real initializer).
class Recording final : public mpc::CycleInitializer {
 public:
  explicit Recording(std::unique_ptr<mpc::CycleInitializer> inner) : inner_(std::move(inner)) {}
  const char* name() const override { return inner_->name(); }
  planner::Task prepare(const planner::Task& task, const mpc::UserGoal& goal) override {
    in_task = task;
    return inner_->prepare(task, goal);
  }
  std::vector<double> guess(const planner::TrajectoryProblem& problem, const mpc::MpcPlan* previous,
                            double t_next) override {
    std::vector<double> x = inner_->guess(problem, previous, t_next);
    violations = groupViolations(problem, x, &worst);
    feet.clear();
    const planner::ProblemLayout& L = *problem.layout();
    const planner::Vec3 c = problem.task().start.position;
    for (int i = 0; i < 4; ++i) {
      const auto& f = L.feet[static_cast<std::size_t>(i)];
      const double* b = x.data() + f.offset;
      char buf[200];
      std::snprintf(buf, sizeof(buf), "\n    foot %d %s t_start %.2f st1 %.2f (nom %.2f) sw %.2f (nom %.2f) P1-c (%.2f %.2f) P2-c (%.2f %.2f)", i,
                    f.starts_in_swing ? "swing" : "stance", f.t_start, b[0], f.nominal_stance1, b[1], f.nominal_swing,
                    b[2] - c.x(), b[3] - c.y(), b[11] - c.x(), b[12] - c.y());
      feet += buf;
    }
    return x;
  }
  planner::Task in_task;
  std::string violations, feet;
  double worst = 0.0;

 private:
  std::unique_ptr<mpc::CycleInitializer> inner_;
};

}  // namespace

int main(int argc, char** argv) {
  std::string model_path = std::string(STRIDE_MODELS_DIR) + "/lmtr_flat_v2.lmtr", init = "lmtr";
  std::vector<std::pair<std::string, double>> planner_params;
  double rate = 5.0, goal_x = 4.0, speed = 0.7;
  int max_iter = 10, cycles = 20;
  bool quiet = false;
  double gamma_distance = 1.1, duty = 0.5, cycle_factor = 0.5;
  lmtr::LmtrCycleOptions lo;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quiet" || a == "--no-keep" || a == "--keep-stance-only" || a == "--no-reuse" || a == "--c2" || a == "--no-force-fit") {
      quiet = quiet || a == "--quiet";
      if (a == "--no-keep") lo.keep_task_lift_offs = false;
      if (a == "--keep-stance-only") lo.keep_swing_feet_lift_offs = false;
      if (a == "--no-reuse") lo.reuse_previous = false;
      if (a == "--c2") lo.make_base_c2 = true;
      if (a == "--no-force-fit") lo.fit_forces = false;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "stride_lmtr_replay: '%s' needs a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--model") model_path = v;
    else if (a == "--init") init = v;
    else if (a == "--rate") rate = std::stod(v);
    else if (a == "--max-iter") max_iter = std::stoi(v);
    else if (a == "--cycles") cycles = std::stoi(v);
    else if (a == "--goal") goal_x = std::stod(v);
    else if (a == "--speed") speed = std::stod(v);
    else if (a == "--gamma") gamma_distance = std::stod(v);
    else if (a == "--duty") duty = std::stod(v);
    else if (a == "--speed-step") lo.speed_step = std::stod(v);
    else if (a == "--cycle-factor") cycle_factor = std::stod(v);
    else if (a == "--param") {
      const auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0) {
        std::fprintf(stderr, "stride_lmtr_replay: --param wants NAME=VALUE, got '%s'\n", v.c_str());
        return 2;
      }
      const std::string value = v.substr(eq + 1);
      std::size_t used = 0;
      double number = 0.0;
      try {
        number = std::stod(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != value.size()) {
        std::fprintf(stderr, "stride_lmtr_replay: --param %s: '%s' is not a number\n", v.substr(0, eq).c_str(), value.c_str());
        return 2;
      }
      planner_params.emplace_back(v.substr(0, eq), number);
    }
    else {
      std::fprintf(stderr, "stride_lmtr_replay: unknown option '%s'\n", a.c_str());
      return 2;
    }
  }
  try {
    const robot::RobotDescription robot = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
    const planner::PlannerModel pm = planner::makePlannerModel(robot);
    planner::PlannerParams params;
    params.w_base_height = 10.0;  // as the walking stack
    params.w_base_attitude = 10.0;
    for (const auto& [name, value] : planner_params) planner::setParam(params, name, value);
    mpc::MpcConfig cfg;
    cfg.gait.horizon = 1.2;
    cfg.gait.timing.duty_factor = duty;
    cfg.gait.timing.cycle_factor = cycle_factor;
    cfg.gait.timing.offsets = {0.02, 0.27, 0.27, 0.02};
    cfg.limits.max_distance = speed * cfg.gait.horizon;
    cfg.solver.max_iterations = max_iter;
    std::unique_ptr<mpc::CycleInitializer> inner;
    if (init == "lmtr") {
      auto a = std::make_unique<lmtr::LmtrCycleInitializer>(lmtr::LmtrInitializer::fromFile(model_path, lmtr::TaskKind::kFlat),
                                                           gamma_distance);
      a->options() = lo;
      inner = std::move(a);
    } else if (init == "heuristic")
      inner = std::make_unique<mpc::RecedingHeuristic>();
    else
      throw std::invalid_argument("--init must be lmtr or heuristic");
    auto rec = std::make_unique<Recording>(std::move(inner));
    Recording* recording = rec.get();
    mpc::MpcController controller(robot, pm, params, cfg, std::move(rec));
    auto terrain = std::make_shared<terrain::FlatTerrain>(0.0);
    const planner::Task stand = planner::standingTask(pm, terrain, 0.0, 0.0, 0.0);
    mpc::Measurement now;
    now.t = 0.0;
    now.com = stand.start;
    for (int i = 0; i < 4; ++i) {
      now.foot[static_cast<std::size_t>(i)] = stand.feet[static_cast<std::size_t>(i)].position;
      now.contact[static_cast<std::size_t>(i)] = true;
    }
    std::shared_ptr<const mpc::MpcPlan> plan;
    const double period = 1.0 / rate;
    int accepted = 0, rejected = 0;
    double max_vx = 0.0;
    nlohmann::json rows = nlohmann::json::array();
    for (int k = 0; k < cycles; ++k) {
      const double t_k = k * period, t_next = t_k + period;
      if (plan) now = mpc::measurementOnPlan(*plan, t_k);
      mpc::CycleReport report;
      auto next = controller.cycle(k, t_next, now, nullptr, mpc::UserGoal{goal_x, 0.0, 0.0}, terrain, plan.get(), &report);
      std::string clocks;
      for (const auto& f : recording->in_task.feet) {
        char b[48];
        std::snprintf(b, sizeof(b), " %s%.2f", f.phase == planner::FootPhase::kStance ? "st" : "sw",
                      f.phase == planner::FootPhase::kStance ? f.time_in_phase : f.swing_duration - f.time_in_phase);
        clocks += b;
      }
      if (!quiet)
        std::fprintf(stderr, "cycle %d t_next %.2f x %.3f vx %.2f feet%s | guess %.3g:%s | %s %d it, %s\n", k, t_next,
                     now.com.position.x(), now.com.linear_velocity.x(), clocks.c_str(), recording->worst,
                     recording->violations.c_str(), report.accepted ? "accepted" : "REJECTED", report.stats.iterations,
                     report.accepted ? "" : report.reason.c_str());
      if (!quiet && std::getenv("REPLAY_FEET")) std::fprintf(stderr, "%s\n", recording->feet.c_str());
      rows.push_back({{"cycle", k}, {"guess_violation", recording->worst}, {"accepted", report.accepted},
                      {"final_violation", report.stats.final_inf_pr}, {"iterations", report.stats.iterations}});
      if (next) {
        plan = next;
        ++accepted;
        for (double t = 0.0; t <= period; t += 0.02) max_vx = std::max(max_vx, plan->sample(plan->t0 + t).base_linear_velocity.x());
      } else {
        ++rejected;
        if (!plan || !plan->covers(t_next + period)) {
          std::fprintf(stderr, "cycle %d: no plan covers the next cycle: stop\n", k);
          break;
        }
      }
    }
    nlohmann::json overrides = nlohmann::json::object();
    for (const auto& [name, value] : planner_params) overrides[name] = value;
    nlohmann::json out{{"init", init}, {"model", init == "lmtr" ? model_path : ""}, {"planner_params", overrides},
                       {"rate_hz", rate}, {"max_iter", max_iter}, {"accepted", accepted},
                       {"rejected", rejected}, {"max_planned_vx", max_vx},
                       {"x_end", plan ? plan->sample(plan->t0 + period).base_position.x() : 0.0}, {"cycles", rows}};
    std::cout << out.dump() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stride_lmtr_replay: %s\n", e.what());
    return 1;
  }
}
