// stride_walk_debug: the walking loop in one process, one thread, no LCM: the simulator's physics
// (stride_sim_core), the whole-body controller and the MPC cycles run in sim-time order, so a
// trot can be stepped through and its per-tick controller figures printed (QP solved, iterations,
// foot modes, swing errors, torques). A diagnosis tool, not the runtime: the onboard threads,
// the HAL and in-solver updates are left out.
//
// usage: stride_walk_debug --scenario FILE [--gait walk|trot] [--mpc-hz F] [--max-iter N]
//                          [--duration S] [--print-every S] [--max-speed V] [--w-height W] [--w-attitude W]
// Defaults are the runtime's trot settings.
#include <stride/mpc/mpc_controller.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/wbc/controller_model.hpp>
#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include "simulator.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

using namespace stride;

namespace {
wbc::WbcState toState(const stride_lcm::robot_state_t& m) {
  wbc::WbcState s;
  s.time = static_cast<double>(m.utime) * 1e-6;
  s.base_pos = wbc::Vec3(m.base_pos[0], m.base_pos[1], m.base_pos[2]);
  s.base_quat = Eigen::Quaterniond(m.base_quat[0], m.base_quat[1], m.base_quat[2], m.base_quat[3]).normalized();
  s.base_lin_vel = wbc::Vec3(m.base_lin_vel[0], m.base_lin_vel[1], m.base_lin_vel[2]);
  s.base_ang_vel = wbc::Vec3(m.base_ang_vel[0], m.base_ang_vel[1], m.base_ang_vel[2]);
  for (int j = 0; j < wbc::kNumJoints; ++j) {
    s.q[j] = m.joint_pos[j];
    s.qd[j] = m.joint_vel[j];
  }
  for (int l = 0; l < wbc::kNumLegs; ++l) s.foot_contact[static_cast<size_t>(l)] = m.foot_contact[l];
  return s;
}
}  // namespace

int main(int argc, char** argv) {
  std::string path;
  double rate = 10.0, duration = 6.0, print_every = 0.02, max_speed = 0.25, w_height = 10.0, w_attitude = 10.0;
  int max_iter = 50;
  bool exact = false, objective_only = false;
  double accept = 5e-2, warm_mu = 0.0;
  bool reuse_duals = false;
  std::vector<std::pair<std::string, std::string>> ipopt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scenario") path = next();
    else if (a == "--mpc-hz") rate = std::stod(next());
    else if (a == "--max-iter") max_iter = std::stoi(next());
    else if (a == "--duration") duration = std::stod(next());
    else if (a == "--print-every") print_every = std::stod(next());
    else if (a == "--max-speed") max_speed = std::stod(next());
    else if (a == "--w-height") w_height = std::stod(next());
    else if (a == "--w-attitude") w_attitude = std::stod(next());
    else if (a == "--exact-hessian") exact = true;
    else if (a == "--reuse-duals") reuse_duals = true;
    else if (a == "--warm-mu") warm_mu = std::stod(next());
    else if (a == "--accept") accept = std::stod(next());
    else if (a == "--objective-hessian") exact = objective_only = true;
    else if (a == "--ipopt") {
      const std::string kv = next();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::cerr << "--ipopt needs name=value\n";
        return 2;
      }
      ipopt.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
    }
    else {
      std::cerr << "stride_walk_debug: unknown option '" << a << "'\n";
      return 2;
    }
  }
  if (path.empty()) {
    std::cerr << "usage: stride_walk_debug --scenario FILE [--mpc-hz F] [--max-iter N] [--duration S] [--print-every S]\n";
    return 2;
  }
  const scenario::Scenario sc = scenario::loadScenarioFile(path);
  const robot::RobotDescription d = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  sim::SimOptions so;
  so.noise = false;
  sim::Simulator simulator(d, sc, so);
  const double dt = 0.0025;
  wbc::WholeBodyController controller(d, wbc::ControllerModel::build(d), wbc::WbcGains{}, dt);
  wbc::StandMotion stand;
  stand.stand_up_duration_s = 0.5;
  wbc::StandReference stand_ref(d, stand);
  const planner::PlannerModel model = planner::makePlannerModel(d);
  mpc::MpcConfig cfg;
  cfg.solver.max_iterations = max_iter;
  cfg.solver.exact_hessian = exact;
  cfg.accept_max_violation = accept;
  cfg.reuse_duals = reuse_duals;
  if (warm_mu > 0.0) {
    cfg.solver.warm_start = true;
    cfg.solver.warm_start_mu = warm_mu;
  }
  cfg.solver.objective_only_hessian = objective_only;
  cfg.solver.ipopt_options.insert(cfg.solver.ipopt_options.end(), ipopt.begin(), ipopt.end());
  cfg.limits.max_distance = max_speed * cfg.gait.horizon;
  planner::PlannerParams params;
  params.w_base_height = w_height;
  params.w_base_attitude = w_attitude;
  mpc::MpcController mpc(d, model, params, cfg, std::make_unique<mpc::RecedingHeuristic>());
  const auto goal = scenario::finalGoal(sc);
  const mpc::UserGoal user{goal ? goal->x : 0.0, goal ? goal->y : 0.0, goal ? goal->yaw_deg * M_PI / 180.0 : 0.0};
  // The scenario's true terrain, as the runtime plans without perception.
  terrain::TerrainPtr ground = std::make_shared<terrain::FlatTerrain>(0.0);
  if (!sc.boxes.empty()) {
    std::vector<terrain::Box> boxes;
    for (const auto& b : sc.boxes) {
      terrain::Box t;
      t.center = Eigen::Vector3d(b.center[0], b.center[1], b.center[2]);
      t.size = Eigen::Vector3d(b.size[0], b.size[1], b.size[2]);
      t.yaw = b.yaw_deg * M_PI / 180.0;
      boxes.push_back(t);
    }
    ground = std::make_shared<terrain::BoxTerrain>(0.0, std::move(boxes));
  }
  std::shared_ptr<const mpc::MpcPlan> active, pending;
  const double start = 1.0, T = 1.0 / rate;
  double next_release = start;
  int64_t k = 0;
  int fails = 0;
  double next_print = 0.0;
  const int ticks = static_cast<int>(std::lround(duration / dt));
  for (int n = 0; n <= ticks; ++n) {
    const stride_lcm::robot_state_t& m = simulator.state();
    const wbc::WbcState s = toState(m);
    const double t = s.time;
    if (pending && t + 1e-9 >= pending->t0) {
      active = pending;
      pending.reset();
    }
    if (t + 1e-9 >= next_release) {
      const mpc::Measurement meas = mpc::measure(s, d, model);
      mpc::CycleReport rep;
      auto plan = mpc.cycle(k++, t + T, meas, nullptr, user, ground, active.get(), &rep);
      std::printf("# t %.3f cycle %lld: %s, %d iterations (%.0f ms), guess inf_pr %.3g (%s), final %.3g (%s) %s\n", t,
                  static_cast<long long>(rep.cycle), plan ? "accepted" : "FAILED", rep.stats.iterations, rep.stats.solve_ms,
                  rep.guess_inf_pr, rep.guess_worst_group.c_str(), rep.stats.final_inf_pr, rep.stats.worst_group.c_str(),
                  rep.reason.c_str());
      if (plan) pending = plan;
      else ++fails;
      next_release += T;
    }
    wbc::WbcReference r;
    if (active && active->covers(t)) {
      r = mpc::toReference(*active, t, model);
    } else {
      if (!stand_ref.started()) {
        wbc::FootArray feet;
        const auto& cm = controller.updateModel(s);
        for (int l = 0; l < 4; ++l) feet[static_cast<size_t>(l)] = cm.footPosition(l);
        stand_ref.start(t, s, feet);
      }
      stand_ref.sample(t, &r);
    }
    const wbc::WbcOutput& out = controller.tick(s, r);
    if (t + 1e-9 >= next_print) {
      next_print += print_every;
      const auto& cm = controller.model();
      const auto& eff = controller.effectiveReference();
      std::printf("t %.3f qp %s it %3d |tau| %5.1f base z %.3f/%.3f x %.3f/%.3f modes", t, out.solved ? "ok " : "BAD",
                  out.iterations, out.tau.cwiseAbs().maxCoeff(), s.base_pos.z(), r.base_pos.z(), s.base_pos.x(), r.base_pos.x());
      for (int l = 0; l < 4; ++l) {
        std::printf(" %c%c dz%+.3f x%.3f/%.3f z%.3f", "SWR"[static_cast<int>(controller.contacts().mode(l))], s.foot_contact[static_cast<size_t>(l)] ? '*' : '.',
                    cm.footPosition(l).z() - eff.foot_pos[static_cast<size_t>(l)].z(), cm.footPosition(l).x(),
                    eff.foot_pos[static_cast<size_t>(l)].x(), cm.footPosition(l).z());
      }
      std::printf(" fz");
      for (int l = 0; l < 4; ++l) std::printf(" %5.0f/%5.0f", out.force[static_cast<size_t>(l)].z(), r.foot_force[static_cast<size_t>(l)].z());
      std::printf("\n");
    }
    stride_lcm::joint_command_t c{};
    c.seq = n + 1;
    c.state_seq = m.seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int j = 0; j < 12; ++j) {
      c.tau_ff[j] = out.tau[j];
      c.q_des[j] = out.q_des[j];
      c.qd_des[j] = out.qd_des[j];
      c.kp[j] = out.kp[j];
      c.kd[j] = out.kd[j];
    }
    simulator.accept(c, m.seq, m.seq);
    simulator.tick();
    if (simulator.fall().fell) {
      std::printf("# FELL at %.3f: %s\n", simulator.fall().time_s, simulator.fall().reason.c_str());
      return 1;
    }
  }
  std::printf("# done: %lld cycles, %d failed, base x %.3f\n", static_cast<long long>(k), fails, simulator.state().base_pos[0]);
  return 0;
}
