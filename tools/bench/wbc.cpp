// stride_bench wbc [--scenario FILE] [--duration S] [--log LCMLOG] [--cases a,b] [--no-rt] --json
// Whole-body controller cost per 400 Hz tick on recorded states. The states are recorded first:
// by default from a closed-loop run of the simulator's physics (stride_sim_core, in process, no
// LCM) with the controller on the scenario (the stand sway and the pushes by default), or read
// from an LCM log (robot_state_t on STRIDE_STATE, e.g. `stride_sil --log`). Then a fresh
// controller replays them in order, warm-started tick to tick as onboard, and each tick's QP
// build (model terms + matrices) and solve (ProxQP + torque recovery) are timed separately.
// Cases:
//   replay            the recorded reference (stand / sway), all feet in stance
//   contact_switching the same states with a trot-like stance schedule (diagonal pairs swap
//                     every 0.2 s): the fixed-size QP only updated ...
//   contact_reinit    ... and the same with ProxQP set up again on every stance change
// One JSON object per case: name, runs, median_ms, p99_ms, max_ms (whole tick), build_ms,
// solve_ms, iterations, failed_solves, setups.
#include "bench.hpp"

#include <simulator.hpp>
#include <stride/robot/robot_description.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride/wbc/controller_model.hpp>
#include <stride/wbc/stand_reference.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <ctime>
#include <chrono>
#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace stride::bench {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDt = 0.0025;

// CPU time of this thread, ms: the tick's own cost, without the time the OS ran others.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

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

wbc::StandMotion motionOf(const scenario::Scenario& sc) {
  wbc::StandMotion mo;
  const auto& bm = sc.base_motion;
  if (bm.type == scenario::BaseMotion::Type::Sway) {
    mo.sway = wbc::BaseSway{bm.lateral_m, bm.yaw_deg * M_PI / 180.0, bm.freq_hz, std::max(bm.start_s, mo.stand_up_duration_s),
                            bm.pitch_deg * M_PI / 180.0, bm.height_m, bm.duration_s};
  }
  return mo;
}

// Closed loop in process: the simulator's physics and the controller, one command per state.
std::vector<stride_lcm::robot_state_t> record(const robot::RobotDescription& d, const scenario::Scenario& sc,
                                             double duration) {
  sim::SimOptions so;
  so.noise = sc.noise.enabled;
  sim::Simulator simulator(d, sc, so);
  wbc::WholeBodyController controller(d, wbc::ControllerModel::build(d), wbc::WbcGains{}, kDt);
  wbc::StandReference ref(d, motionOf(sc));
  std::vector<stride_lcm::robot_state_t> states;
  const int ticks = static_cast<int>(std::lround(duration / kDt));
  states.reserve(static_cast<size_t>(ticks) + 1);
  std::int64_t cmd_seq = 0;
  for (int k = 0; k <= ticks; ++k) {
    const stride_lcm::robot_state_t& m = simulator.state();
    states.push_back(m);
    const wbc::WbcState s = toState(m);
    if (!ref.started()) {
      wbc::FootArray feet;
      const auto& model = controller.updateModel(s);
      for (int l = 0; l < wbc::kNumLegs; ++l) feet[static_cast<size_t>(l)] = model.footPosition(l);
      ref.start(s.time, s, feet);
    }
    wbc::WbcReference r;
    ref.sample(s.time, &r);
    const wbc::WbcOutput& out = controller.tick(s, r);
    stride_lcm::joint_command_t c{};
    c.seq = ++cmd_seq;
    c.state_seq = m.seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int j = 0; j < wbc::kNumJoints; ++j) {
      c.tau_ff[j] = out.tau[j];
      c.q_des[j] = out.q_des[j];
      c.qd_des[j] = out.qd_des[j];
      c.kp[j] = out.kp[j];
      c.kd[j] = out.kd[j];
    }
    if (k == ticks) break;
    simulator.accept(c, m.seq, m.seq);
    simulator.tick();
  }
  if (simulator.fall().fell) throw std::runtime_error("the recording run fell (" + simulator.fall().reason + ")");
  return states;
}

std::vector<stride_lcm::robot_state_t> readLog(const std::string& path) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error("cannot read LCM log '" + path + "'");
  std::vector<stride_lcm::robot_state_t> states;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    if (e->channel != stride_lcm::channels::kState) continue;
    stride_lcm::robot_state_t m;
    if (m.decode(e->data, 0, e->datalen) < 0) continue;
    if (!states.empty() && m.seq <= states.back().seq) continue;  // duplicates, re-sent state 0
    states.push_back(m);
  }
  if (states.empty()) throw std::runtime_error("no robot_state_t on STRIDE_STATE in '" + path + "'");
  return states;
}

struct Stats {
  double median = 0, p99 = 0, max = 0;
};
Stats statsOf(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  s.median = rank(0.5);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}
nlohmann::json toJson(const Stats& s) { return {{"median", s.median}, {"p99", s.p99}, {"max", s.max}}; }

nlohmann::json replay(const std::string& name, const robot::RobotDescription& d, const scenario::Scenario& sc,
                      const std::vector<stride_lcm::robot_state_t>& states, bool switching, bool reinit) {
  wbc::WbcGains g;
  g.reinit_on_contact_change = reinit;
  wbc::WholeBodyController controller(d, wbc::ControllerModel::build(d), g, kDt);
  wbc::StandReference ref(d, motionOf(sc));
  std::vector<double> build_ms, solve_ms, tick_ms, cpu_ms;
  std::vector<int> iterations;
  build_ms.reserve(states.size());
  solve_ms.reserve(states.size());
  tick_ms.reserve(states.size());
  cpu_ms.reserve(states.size());
  double setup_ms = 0;
  for (size_t k = 0; k < states.size(); ++k) {
    wbc::WbcState s = toState(states[k]);
    if (!ref.started()) {
      wbc::FootArray feet;
      const auto& model = controller.updateModel(s);
      for (int l = 0; l < wbc::kNumLegs; ++l) feet[static_cast<size_t>(l)] = model.footPosition(l);
      ref.start(s.time, s, feet);
    }
    wbc::WbcReference r;
    ref.sample(s.time, &r);
    if (switching) {
      // Diagonal pairs (LF+RH, RF+LH) take turns in swing every 0.2 s after 1 s; the measured
      // contacts follow the plan so the stance set really changes.
      const int phase = s.time < 1.0 ? -1 : static_cast<int>(std::floor((s.time - 1.0) / 0.2)) % 2;
      for (int l = 0; l < wbc::kNumLegs; ++l) {
        const bool pair_a = l == 0 || l == 3;
        const bool swing = phase >= 0 && (phase == 0) == pair_a;
        r.contact[static_cast<size_t>(l)] = !swing;
        s.foot_contact[static_cast<size_t>(l)] = !swing;
        if (swing) {
          r.foot_force[static_cast<size_t>(l)].setZero();
          r.foot_pos[static_cast<size_t>(l)].z() += 0.05;
        }
      }
    }
    const double c0 = threadCpuMs();
    const auto t0 = Clock::now();
    controller.buildProblem(s, r);
    const auto t1 = Clock::now();
    controller.solveProblem();
    controller.extractOutput();
    const auto t2 = Clock::now();
    const double c1 = threadCpuMs();
    const double b = std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double v = std::chrono::duration<double, std::milli>(t2 - t1).count();
    if (k == 0) {
      setup_ms = b + v;  // the first tick sets ProxQP up: reported apart
      continue;
    }
    build_ms.push_back(b);
    solve_ms.push_back(v);
    tick_ms.push_back(b + v);
    cpu_ms.push_back(c1 - c0);
    iterations.push_back(controller.output().iterations);
  }
  const Stats t = statsOf(tick_ms);
  std::vector<double> it(iterations.begin(), iterations.end());
  const Stats is = statsOf(it);
  nlohmann::json j;
  j["name"] = name;
  j["runs"] = tick_ms.size();
  j["median_ms"] = t.median;
  j["p99_ms"] = t.p99;
  j["max_ms"] = t.max;
  j["build_ms"] = toJson(statsOf(build_ms));
  j["solve_ms"] = toJson(statsOf(solve_ms));
  j["tick_cpu_ms"] = toJson(statsOf(cpu_ms));
  j["iterations"] = {{"median", is.median}, {"max", is.max}};
  j["failed_solves"] = controller.failedSolves();
  j["setups"] = controller.qp().setups();
  j["first_tick_ms"] = setup_ms;
  j["qp"] = {{"variables", wbc::kNumQpVariables}, {"equalities", wbc::kNumEqualities}, {"inequalities", wbc::kNumInequalities}};
  return j;
}

}  // namespace

int runWbc(int argc, char** argv) {
  std::string scenario_path = std::string(STRIDE_SOURCE_ROOT) + "/scenarios/stand_sway.yaml";
  std::string log_path, cases = "replay,contact_switching,contact_reinit";
  double duration = 6.0;
  bool json = false, rt = true;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--json") json = true;
      else if (a == "--no-rt") rt = false;
      else if (a == "--scenario") scenario_path = value();
      else if (a == "--log") log_path = value();
      else if (a == "--cases") cases = value();
      else if (a == "--duration") {
        const std::string v = value();
        char* end = nullptr;
        duration = std::strtod(v.c_str(), &end);
        if (v.empty() || *end || !(duration > 0.01 && duration < 1e5)) throw std::invalid_argument("--duration: '" + v + "'");
      } else throw std::invalid_argument("unknown option '" + a + "'");
    } catch (const std::exception& e) {
      std::cerr << "stride_bench wbc: " << e.what()
                << "\nusage: stride_bench wbc [--scenario FILE] [--duration S] [--log LCMLOG] [--cases replay,contact_switching,contact_reinit] --json\n";
      return 2;
    }
  }
  if (!json) {
    std::cerr << "stride_bench wbc: --json is required (one JSON object per case)\n";
    return 2;
  }
  // As onboard: SCHED_FIFO and locked memory where permitted, so the wall-clock figures are the
  // controller's and not the scheduler's (the thread CPU time is reported as well).
  bool rt_applied = false, locked = false;
  if (rt) {
    sched_param sp{};
    sp.sched_priority = 80;
    rt_applied = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    if (!rt_applied) std::cerr << "stride_bench wbc: SCHED_FIFO not permitted, timing under the default policy\n";
  }
  try {
    const auto d = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
    const scenario::Scenario sc = scenario::loadScenarioFile(scenario_path);
    const auto states = log_path.empty() ? record(d, sc, duration) : readLog(log_path);
    std::stringstream list(cases);
    std::string c;
    while (std::getline(list, c, ',')) {
      nlohmann::json j;
      if (c == "replay") j = replay("wbc_" + sc.name + "_replay", d, sc, states, false, false);
      else if (c == "contact_switching") j = replay("wbc_" + sc.name + "_contact_switching", d, sc, states, true, false);
      else if (c == "contact_reinit") j = replay("wbc_" + sc.name + "_contact_reinit", d, sc, states, true, true);
      else {
        std::cerr << "stride_bench wbc: unknown case '" << c << "'\n";
        return 2;
      }
      j["rt_priority"] = rt_applied;
      j["memory_locked"] = locked;
      j["states"] = log_path.empty() ? "recorded closed loop (stride_sim_core) " + sc.source : "log " + log_path;
      std::cout << j.dump() << std::endl;
    }
  } catch (const std::exception& e) {
    std::cerr << "stride_bench wbc: " << e.what() << "\n";
    return 3;
  }
  return 0;
}

}  // namespace stride::bench
