// stride_onboard: the onboard runtime process. Speaks the HAL over LCM with stride_sim (lockstep)
// or a robot driver (real time), tracks a stand posture or the scenario's scripted base motion
// with the whole-body controller, and prints one JSON summary as the last stdout line.

#include <stride/runtime/lcm_hal.hpp>
#include <stride/runtime/onboard.hpp>
#ifdef STRIDE_HAVE_MPC
#include <stride/runtime/walking.hpp>
#endif

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

namespace {

const char* kUsage =
    "usage: stride_onboard --scenario FILE [options]\n"
    "  --gait stand|walk|trot|lmtr  overrides the scenario's gait (lmtr: the learned initializer)\n"
    "  --mpc-hz F                   MPC rate (default: the scenario's mpc_hz, else walk 1, trot 10)\n"
    "  --max-iter N                 Ipopt iterations per MPC cycle (default: walk 30, trot 20)\n"
    "  --max-speed MPS              walk/trot/lmtr: segment goals advance at most this fast (default: the\n"
    "                               gait's: walk 0.1, trot 0.35, lmtr 0.7 m/s)\n"
    "  --planner-param NAME=VALUE   set a PlannerParams field after the gait's own settings (repeatable;\n"
    "                               e.g. w_base_linear_rate=0.1), for experiments\n"
    "  --map-param NAME=VALUE       set a map field of the gait preset (repeatable; shadow_fill_radius_m,\n"
    "                               slope_sigma_m, slope_power, slope_weight, riser_cost_weight, riser_cost_falloff,\n"
    "                               hind_riser_margin_m, hind_edge_margin_m, range_of_motion_raise_m,\n"
    "                               clock_lift_offs 0|1, hind_step_clearance 0|1)\n"
    "  --tracking-csv PATH          write planned vs executed base and feet (walk, trot)\n"
    "  --lmtr-model PATH            gait lmtr: the model file (default models/lmtr_flat_v2.lmtr, models/lmtr_terrain_v1.lmtr)\n"
    "  --solver-csv PATH            write cost and inf_pr per iteration per MPC cycle (walk, trot)\n"
    "  --cycle-csv PATH             write one row per MPC cycle: the guess's worst violation, how far the\n"
    "                               in-solver updates moved the target, iterations, outcome (walk, trot)\n"
    "  --mode lockstep|realtime     lockstep (default): one tick per state, sim time as the clock\n"
    "  --duration S                 runtime seconds to run (default: the scenario's duration_s;\n"
    "                               0: until the state stream ends)\n"
    "  --lcm-url URL                default udpm://239.255.76.67:7667?ttl=0\n"
    "  --stand-up-s S               stand-up (min-jerk to the nominal height) duration (default 1)\n"
    "  --startup-timeout-s S        wait for the first state (default 30)\n"
    "  --stream-end-timeout-s S     no state this long ends the run (default 2)\n"
    "  --watchdog-ms MS             real time: no fresh state this long -> damping (default 10)\n"
    "  --stop-commands-at S         fault injection: stop sending commands at runtime time S\n"
    "  --perception auto|on|off     walk/trot: plan on the perceived 6 Hz height map (auto, default:\n"
    "                               when depth frames arrive before the first MPC cycle; off: the\n"
    "                               scenario's true terrain)\n"
    "  --depth-dropout S,D          fault injection: the perception discards depth stamped in [S, S+D)\n"
    "Real time (--mode realtime; the same threads as lockstep, only the clock differs):\n"
    "  --wbc-cpu N, --mpc-cpu N     pin the WBC / MPC thread to a CPU (default: not pinned)\n"
    "  --perception-cpu N           pin the perception thread (default: the MPC's CPU when given,\n"
    "                               so that it stays off the WBC's)\n"
    "  --no-rt                      do not ask for SCHED_FIFO (default: WBC 80 > MPC 60 > perception 40)\n"
    "  --no-stop-at-goal            keep trotting in place at the goal (default: stop there and stand)\n"
    "  --delay-compensation auto|off|MS  actuation delay the WBC predicts its state through (default auto:\n"
    "                               estimated from the applied torques the robot side reports; MS: fixed)\n"
    "  --no-mlock                   do not lock memory (default: mlockall where permitted)\n"
    "  --share-wbc-cpu              let the other threads run on the WBC's CPU too (default with\n"
    "                               --wbc-cpu: every other thread, LCM's receive threads included,\n"
    "                               is kept off it)\n"
    "  Where SCHED_FIFO, affinity or mlockall are not permitted, one line on stderr says so, the run\n"
    "  goes on, and timing_stats_t (rt_priority, memory_locked) and the summary carry the flags.\n";

[[noreturn]] void usageError(const std::string& msg) {
  std::cerr << "stride_onboard: " << msg << "\n" << kUsage;
  std::exit(2);
}

double number(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) usageError(opt + ": '" + v + "' is not a number");
  if (d < lo || d > hi) usageError(opt + ": " + v + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace stride::runtime;
  OnboardConfig cfg;
  cfg.lcm_url = kDefaultLcmUrl;
  std::string gait, tracking_csv, solver_csv, cycle_csv, lmtr_model;
  double mpc_hz = 0.0;
  int max_iter = 0;
  double max_speed = 0.0;
  std::vector<std::pair<std::string, double>> planner_params;
  std::vector<std::pair<std::string, double>> map_params;
  std::string perception = "auto";
  double dropout_from = -1.0, dropout_for = 0.0;
  int mpc_cpu = -1, perception_cpu = -1;
  bool realtime_priorities = true;
  bool stop_at_goal = true;
  for (int i = 1; i < argc; ++i) {
    const std::string opt = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usageError(opt + " needs a value");
      return argv[++i];
    };
    if (opt == "--help" || opt == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (opt == "--scenario") cfg.scenario_path = value();
    else if (opt == "--gait") gait = value();
    else if (opt == "--mode") {
      const std::string m = value();
      if (m != "lockstep" && m != "realtime") usageError("--mode must be lockstep or realtime");
      cfg.lockstep = m == "lockstep";
    } else if (opt == "--duration") {
      cfg.duration_s = number(opt, value(), 0.0, 1e6);
      if (cfg.duration_s == 0.0) cfg.duration_s = -1.0;  // until the stream ends
    }
    else if (opt == "--lcm-url") cfg.lcm_url = value();
    else if (opt == "--stand-up-s") cfg.stand_up_s = number(opt, value(), 0.01, 60);
    else if (opt == "--startup-timeout-s") cfg.loop.startup_timeout = fromSeconds(number(opt, value(), 0.01, 1e5));
    else if (opt == "--stream-end-timeout-s") cfg.loop.stream_end_timeout = fromSeconds(number(opt, value(), 0.01, 1e5));
    else if (opt == "--watchdog-ms") cfg.loop.watchdog = fromSeconds(number(opt, value(), 1, 1e6) * 1e-3);
    else if (opt == "--stop-commands-at") cfg.loop.stop_commands_after_s = number(opt, value(), 0, 1e6);
    else if (opt == "--mpc-hz") mpc_hz = number(opt, value(), 0.1, 100);
    else if (opt == "--max-iter") max_iter = static_cast<int>(number(opt, value(), 1, 10000));
    else if (opt == "--max-speed") max_speed = number(opt, value(), 0.01, 1.5);
    else if (opt == "--planner-param" || opt == "--map-param") {
      const std::string kv = value();
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) usageError(opt + " needs NAME=VALUE, got '" + kv + "'");
      const std::string name = kv.substr(0, eq);
      const double v = number(opt, kv.substr(eq + 1), -1e9, 1e9);
      const bool planner = opt == "--planner-param";
#ifdef STRIDE_HAVE_MPC
      try {  // an unknown name is a usage error now, not at the first cycle
        if (planner) {
          stride::planner::PlannerParams probe;
          stride::planner::setParam(probe, name, v);
        } else {
          stride::runtime::GaitPreset probe;
          stride::runtime::setMapParam(probe, name, v);
        }
      } catch (const std::exception& e) {
        usageError(opt + ": " + e.what());
      }
#endif
      (planner ? planner_params : map_params).emplace_back(name, v);
    }
    else if (opt == "--tracking-csv") tracking_csv = value();
    else if (opt == "--solver-csv") solver_csv = value();
    else if (opt == "--cycle-csv") cycle_csv = value();
    else if (opt == "--lmtr-model") lmtr_model = value();
    else if (opt == "--perception") {
      perception = value();
      if (perception != "auto" && perception != "on" && perception != "off") usageError("--perception must be auto, on or off");
    } else if (opt == "--depth-dropout") {
      const std::string v = value();
      const size_t comma = v.find(',');
      if (comma == std::string::npos) usageError("--depth-dropout needs START,DURATION (seconds)");
      dropout_from = number(opt, v.substr(0, comma), 0, 1e6);
      dropout_for = number(opt, v.substr(comma + 1), 0, 1e6);
    }
    else if (opt == "--wbc-cpu") cfg.loop.cpu = static_cast<int>(number(opt, value(), 0, 1023));
    else if (opt == "--mpc-cpu") mpc_cpu = static_cast<int>(number(opt, value(), 0, 1023));
    else if (opt == "--perception-cpu") perception_cpu = static_cast<int>(number(opt, value(), 0, 1023));
    else if (opt == "--delay-compensation") {
      const std::string v = value();
      if (v == "auto") cfg.loop.delay_compensation = WbcLoopOptions::DelayCompensation::Auto;
      else if (v == "off") cfg.loop.delay_compensation = WbcLoopOptions::DelayCompensation::Off;
      else {
        cfg.loop.delay_compensation = WbcLoopOptions::DelayCompensation::Fixed;
        cfg.loop.fixed_delay_ticks = static_cast<int>(std::lround(number(opt, v, 0, 80) / 2.5));
      }
    }
    else if (opt == "--no-stop-at-goal") stop_at_goal = false;
    else if (opt == "--no-rt") realtime_priorities = false;
    else if (opt == "--no-mlock") cfg.lock_memory = false;
    else if (opt == "--share-wbc-cpu") cfg.exclusive_wbc_cpu = false;
    else usageError("unknown option '" + opt + "'");
  }
  if (!realtime_priorities) cfg.loop.rt_priority = 0;
  if (cfg.scenario_path.empty()) usageError("--scenario FILE is required");
  try {
    cfg.scenario = stride::scenario::loadScenarioFile(cfg.scenario_path);
  } catch (const std::exception& e) {
    std::cerr << "stride_onboard: " << e.what() << "\n";
    return 3;
  }
  try {
    const stride::scenario::Gait g = gait.empty() ? cfg.scenario.gait : stride::scenario::parseGait(gait);
    cfg.scenario.gait = g;
    if (g != stride::scenario::Gait::Stand) {
#ifdef STRIDE_HAVE_MPC
      cfg.extension = [=](const OnboardConfig& c, const stride::robot::RobotDescription& robot, RuntimeClock* clock) {
        WalkingOptions o;
        o.scenario = c.scenario;
        o.lockstep = c.lockstep;
        o.lcm_url = c.lcm_url;
        o.start_s = c.stand_up_s + 0.5;
        o.rate_hz = mpc_hz;
        o.max_iterations = max_iter;
        o.max_speed_mps = max_speed;
        o.planner_params = planner_params;
        o.map_params = map_params;
        o.tracking_csv = tracking_csv;
        o.stop_at_goal = stop_at_goal;
        o.solver_csv = solver_csv;
        o.cycle_csv = cycle_csv;
        o.mpc_cpu = mpc_cpu;
        o.perception_cpu = perception_cpu >= 0 ? perception_cpu : mpc_cpu;
        if (!realtime_priorities) o.mpc_rt_priority = o.perception_rt_priority = 0;
        o.lmtr_model = lmtr_model;
        o.perception = perception == "on"    ? WalkingOptions::Perception::On
                       : perception == "off" ? WalkingOptions::Perception::Off
                                             : WalkingOptions::Perception::Auto;
        o.depth_ignore_from_s = dropout_from;
        o.depth_ignore_for_s = dropout_for;
        return std::unique_ptr<OnboardExtension>(std::make_unique<WalkingStack>(o, robot, clock));
      };
#else
      std::cerr << "stride_onboard: gait '" << stride::scenario::gaitName(g) << "' needs the MPC, not built here\n";
      return 5;
#endif
    }
  } catch (const std::exception& e) {
    usageError(std::string("--gait: ") + e.what());
  }
  try {
    std::cout << runOnboard(cfg) << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "stride_onboard: " << e.what() << "\n";
    return 4;
  }
  return 0;
}
