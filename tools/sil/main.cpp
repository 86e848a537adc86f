// stride_sil: runs one scenario with stride_sim and stride_onboard as two processes over LCM in
// lockstep and prints one JSON report as the last line of stdout.
//
// How the report is made: both processes print one JSON object as their last stdout line when
// they end; stride_sil captures both through pipes and merges them (the sim gives the executed
// trajectory's digest, falls, pushes, watchdog trips and rejected commands; the onboard gives the
// WBC timing, tracking errors against its reference and rejected states). Both objects are also
// kept whole under "sim" and "onboard".
//
// LCM isolation: the default udpm group with ttl=0 (never leaves the host), on a port derived
// from this process's pid so concurrent runs (ctest -j) do not hear each other; --lcm-url
// overrides. Tests additionally run inside a private network namespace (tools/test.sh).

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

const char* kUsage =
    "usage: stride_sil --scenario FILE [options]\n"
    "  --gait stand|walk|trot|lmtr   overrides the scenario's gait (lmtr: the learned initializer)\n"
    "  --mpc-hz F                    MPC rate (default: the scenario's mpc_hz, else walk 1, trot 10)\n"
    "  --max-iter N                  Ipopt iterations per MPC cycle (default: the gait preset's: walk 30, trot 20, lmtr 30)\n"
    "  --lmtr-model FILE             gait lmtr: passed to stride_onboard (default models/lmtr_flat_v2.lmtr, models/lmtr_terrain_v1.lmtr)\n"
    "  --max-speed MPS               passed to stride_onboard: segment goals advance at most this fast\n"
    "                                (default: the gait preset's: walk 0.1, trot 0.35, lmtr 0.7 m/s)\n"
    "  --frames DIR                  the simulator renders PNG frames into DIR (every 0.5 s of sim time)\n"
    "  --frames-every S              with --frames: sim seconds between frames (default 0.5)\n"
    "  --artifacts DIR               walk/trot: write DIR/tracking.csv (planned vs executed) and\n"
    "                                DIR/solver.csv (cost, inf_pr per iteration per cycle) and\n"
    "                                DIR/cycles.csv (per cycle: the guess's worst violation, how far the\n"
    "                                in-solver updates moved the target, iterations, outcome)\n"
    "  --duration S                  sim time (default: the scenario's duration_s)\n"
    "  --seed N                      sensor-noise seed for the simulator\n"
    "  --log PATH                    record all LCM traffic to PATH with stride_record (no drops)\n"
    "  --report PATH                 also write the JSON report there\n"
    "  --initial stand|crouch        initial pose (default stand; crouch: stand up first)\n"
    "  --lcm-url URL                 default udpm://239.255.76.67:<7700 + pid % 10000>?ttl=0&recv_buf_size=4194304\n"
    "  --no-depth                    the simulator does not publish depth frames\n"
    "  --realtime                    both processes free-running on the steady clock (not lockstep:\n"
    "                                no determinism, the sim's watchdog damps when commands are late)\n"
    "  --planner-param NAME=VALUE    passed to stride_onboard (repeatable)\n"
    "  --map-param NAME=VALUE        passed to stride_onboard (repeatable)\n"
    "  --wbc-cpu N                   real time: the onboard's WBC on CPU N, its other threads off it\n"
    "  --share-wbc-cpu               with --wbc-cpu: the other threads may run there too\n"
    "  --inject-faults               publish malformed, non-finite, duplicate and out-of-order\n"
    "                                states and bad commands during the run (counted in the report)\n"
    "  --stop-commands-at S          fault: the onboard stops commanding at sim time S\n"
    "  --stop-on-fall                end the run when the robot falls (the report says fell and why)\n"
    "  --max-wall-s S                give up after S wall seconds (default 600)\n";

[[noreturn]] void usageError(const std::string& msg) {
  std::cerr << "stride_sil: " << msg << "\n" << kUsage;
  std::exit(2);
}

double number(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) usageError(opt + ": '" + v + "' is not a number");
  if (d < lo || d > hi) usageError(opt + ": " + v + " is out of range");
  return d;
}

struct Args {
  std::string scenario, gait, log, report, initial = "stand", lcm_url, artifacts, frames, lmtr_model;
  std::optional<double> mpc_hz, duration, stop_commands_at, max_iter, max_speed;
  std::optional<int> wbc_cpu;
  std::vector<std::string> planner_params;
  std::vector<std::string> map_params;
  std::optional<unsigned long long> seed;
  bool no_depth = false, inject = false, realtime = false, stop_on_fall = false, share_wbc_cpu = false;
  double max_wall_s = 600;
  double frames_every_s = 0.5;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string opt = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usageError(opt + " needs a value");
      return argv[++i];
    };
    if (opt == "--help" || opt == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else if (opt == "--scenario") a.scenario = value();
    else if (opt == "--gait") a.gait = value();
    else if (opt == "--mpc-hz") a.mpc_hz = number(opt, value(), 0.1, 100);
    else if (opt == "--wbc-cpu") a.wbc_cpu = static_cast<int>(number(opt, value(), 0, 1023));
    else if (opt == "--max-iter") a.max_iter = number(opt, value(), 1, 10000);
    else if (opt == "--max-speed") a.max_speed = number(opt, value(), 0.01, 1.5);
    else if (opt == "--lmtr-model") a.lmtr_model = value();
    else if (opt == "--planner-param") a.planner_params.push_back(value());
    else if (opt == "--map-param") a.map_params.push_back(value());
    else if (opt == "--artifacts") a.artifacts = value();
    else if (opt == "--frames") a.frames = value();
    else if (opt == "--frames-every") a.frames_every_s = number(opt, value(), 0.0025, 1e6);
    else if (opt == "--duration") a.duration = number(opt, value(), 0.0025, 1e6);
    else if (opt == "--seed") {
      const std::string v = value();
      char* end = nullptr;
      const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || v[0] == '-') usageError("--seed: '" + v + "' is not a non-negative integer");
      a.seed = s;
    } else if (opt == "--log") a.log = value();
    else if (opt == "--report") a.report = value();
    else if (opt == "--initial") {
      a.initial = value();
      if (a.initial != "stand" && a.initial != "crouch") usageError("--initial must be stand or crouch");
    } else if (opt == "--lcm-url") a.lcm_url = value();
    else if (opt == "--no-depth") a.no_depth = true;
    else if (opt == "--stop-on-fall") a.stop_on_fall = true;
    else if (opt == "--realtime") a.realtime = true;
    else if (opt == "--share-wbc-cpu") a.share_wbc_cpu = true;
    else if (opt == "--inject-faults") a.inject = true;
    else if (opt == "--stop-commands-at") a.stop_commands_at = number(opt, value(), 0, 1e6);
    else if (opt == "--max-wall-s") a.max_wall_s = number(opt, value(), 1, 1e7);
    else usageError("unknown option '" + opt + "'");
  }
  if (a.scenario.empty()) usageError("--scenario FILE is required");
  return a;
}

// A child process whose stdout is captured through a pipe (stderr goes to ours).
struct Child {
  pid_t pid = -1;
  int out_fd = -1;
  std::string out;
  int status = 0;
  bool exited = false;
};

Child spawn(const std::vector<std::string>& argv, bool capture) {
  int fds[2] = {-1, -1};
  if (capture && pipe(fds) != 0) throw std::runtime_error("pipe failed");
  Child c;
  c.pid = fork();
  if (c.pid < 0) throw std::runtime_error("fork failed");
  if (c.pid == 0) {
    if (capture) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      close(fds[1]);
    } else {
      const int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, STDOUT_FILENO);
    }
    std::vector<char*> args;
    for (const auto& s : argv) args.push_back(const_cast<char*>(s.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "stride_sil: cannot start %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  if (capture) {
    close(fds[1]);
    c.out_fd = fds[0];
  }
  return c;
}

// Reads what the children print until both exited (or the wall limit passed).
void collect(std::vector<Child*> kids, double max_wall_s) {
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    bool all_done = true;
    for (Child* k : kids) {
      if (k->out_fd >= 0) {
        char buf[4096];
        fd_set fds;
        FD_ZERO(&fds);
        FD_SET(k->out_fd, &fds);
        timeval tv{0, 20000};
        if (select(k->out_fd + 1, &fds, nullptr, nullptr, &tv) > 0) {
          const ssize_t n = read(k->out_fd, buf, sizeof buf);
          if (n > 0) k->out.append(buf, static_cast<size_t>(n));
          else {
            close(k->out_fd);
            k->out_fd = -1;
          }
        }
      }
      if (!k->exited && waitpid(k->pid, &k->status, WNOHANG) == k->pid) {
        k->exited = true;
        // A failed partner is not coming back: a lockstep sim would otherwise wait out the wall
        // limit for commands (10 min for a missing LMTR model file).
        if (!(WIFEXITED(k->status) && WEXITSTATUS(k->status) == 0))
          for (Child* other : kids)
            if (!other->exited) kill(other->pid, SIGTERM);
      }
      if (!k->exited || k->out_fd >= 0) all_done = false;
    }
    if (all_done) return;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > max_wall_s) {
      for (Child* k : kids)
        if (!k->exited) kill(k->pid, SIGTERM);
      max_wall_s += 5;  // give them a moment to print their summaries
    }
  }
}

std::optional<nlohmann::json> lastJsonLine(const std::string& out) {
  std::istringstream in(out);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty() && line[0] == '{') last = line;
  if (last.empty()) return std::nullopt;
  try {
    return nlohmann::json::parse(last);
  } catch (...) {
    return std::nullopt;
  }
}

// Publishes faults into the running system and counts them.
struct Injector {
  lcm::LCM* lcm = nullptr;
  std::map<std::string, std::int64_t> states, commands;
  std::int64_t seen = 0, last_injected = -1;
  void onState(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::robot_state_t* s) {
    ++seen;
    // Once per chosen seq: the injector hears its own copies on the same channel.
    if (s->seq < 40 || s->seq % 97 != 0 || s->seq <= last_injected) return;
    last_injected = s->seq;
    // Malformed: bytes that do not decode as robot_state_t.
    const char junk[] = "not a robot_state_t";
    lcm->publish(stride_lcm::channels::kState, junk, sizeof junk);
    ++states["malformed"];
    stride_lcm::robot_state_t bad = *s;
    bad.seq = s->seq + 1;
    bad.joint_vel[4] = std::nan("");
    lcm->publish(stride_lcm::channels::kState, &bad);
    ++states["non_finite"];
    stride_lcm::robot_state_t old = *s;
    old.seq = s->seq - 20;
    old.utime = s->utime - 50000;
    lcm->publish(stride_lcm::channels::kState, &old);
    ++states["out_of_order"];
    lcm->publish(stride_lcm::channels::kState, s);  // a copy: duplicate (or out of order if late)
    ++states["duplicate_or_out_of_order"];
    stride_lcm::joint_command_t c{};
    c.seq = 1000000000000LL + s->seq;  // above any real seq: only the NaN can reject it
    c.state_seq = s->seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    c.tau_ff[0] = std::nan("");
    lcm->publish(stride_lcm::channels::kCommand, &c);
    ++commands["non_finite"];
    stride_lcm::joint_command_t w{};
    w.seq = 1000000000000LL + s->seq;
    w.state_seq = s->seq + 7;
    w.mode = stride_lcm::joint_command_t::MODE_DAMPING;
    lcm->publish(stride_lcm::channels::kCommand, &w);
    ++commands["wrong_state_seq"];
  }
};

std::string binPath(const char* name) {
  // Next to this executable (build/bin), else the build-time directory.
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n > 0) {
    self[n] = 0;
    std::string dir(self);
    dir = dir.substr(0, dir.rfind('/'));
    const std::string p = dir + "/" + name;
    if (access(p.c_str(), X_OK) == 0) return p;
  }
  return std::string(STRIDE_BIN_DIR) + "/" + name;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  stride::scenario::Scenario sc;
  try {
    sc = stride::scenario::loadScenarioFile(args.scenario);
  } catch (const std::exception& e) {
    std::cerr << "stride_sil: " << e.what() << "\n";
    return 3;
  }
  stride::scenario::Gait gait = sc.gait;
  if (!args.gait.empty()) {
    try {
      gait = stride::scenario::parseGait(args.gait);
    } catch (const std::exception& e) {
      usageError(std::string("--gait: ") + e.what());
    }
  }
  const bool walking = gait != stride::scenario::Gait::Stand;
  const double duration = args.duration ? *args.duration : sc.duration_s;
  const std::string url =
      args.lcm_url.empty() ? "udpm://239.255.76.67:" + std::to_string(7700 + getpid() % 10000) + "?ttl=0&recv_buf_size=4194304"
                           : args.lcm_url;
  signal(SIGPIPE, SIG_IGN);

  // Optional recorder first, so it sees the whole run.
  Child logger;
  bool have_logger = false;
  if (!args.log.empty()) {
    // stride_record, not lcm-logger: lcm-logger keeps LCM's 30-message subscription queue and
    // dropped states and commands on a loaded machine, even at SCHED_FIFO (tools/record/main.cpp).
    logger = spawn({binPath("stride_record"), "--lcm-url", url, "--force", "--rt-priority", "1", "--out", args.log}, true);
    have_logger = true;
    // Wait until the logger records (a probe message shows up in its file), so the run's first
    // state is in the log.
    lcm::LCM probe(url);
    bool ready = false;
    for (int i = 0; i < 300 && probe.good() && !ready; ++i) {
      const char ping[] = "probe";
      probe.publish("STRIDE_SIL_LOGGER_PROBE", ping, sizeof ping);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      std::ifstream f(args.log, std::ios::binary | std::ios::ate);
      ready = f && f.tellg() > 0;
    }
    if (!ready) {
      std::cerr << "stride_sil: stride_record did not start recording to " << args.log << "\n";
      kill(logger.pid, SIGINT);
      waitpid(logger.pid, &logger.status, 0);
      return 6;
    }
  }

  std::unique_ptr<lcm::LCM> inject_lcm;
  Injector injector;
  std::atomic<bool> inject_stop{false};
  std::thread inject_thread;
  if (args.inject) {
    inject_lcm = std::make_unique<lcm::LCM>(url);
    if (!inject_lcm->good()) {
      std::cerr << "stride_sil: LCM could not start on " << url << "\n";
      return 6;
    }
    injector.lcm = inject_lcm.get();
    inject_lcm->subscribe(stride_lcm::channels::kState, &Injector::onState, &injector);
    inject_thread = std::thread([&] {
      while (!inject_stop.load()) inject_lcm->handleTimeout(20);
    });
  }
  // A lockstep sim waits this long (wall) for a command before damping a tick: short when the
  // fault test stops the commands, generous otherwise so a loaded machine never trips it.
  const std::string lockstep_timeout = args.stop_commands_at ? "0.005" : "10";
  // The onboard ends after the last state of the duration, or when states stop coming.
  std::vector<std::string> onboard_cmd{binPath("stride_onboard"), "--scenario", args.scenario, "--gait",
                                       stride::scenario::gaitName(gait),
                                       "--duration", std::to_string(duration), "--lcm-url", url,
                                       "--stream-end-timeout-s", "20"};
  if (args.realtime) {
    // The sim's duration decides; the onboard runs until its states stop.
    onboard_cmd[6] = "0";
    onboard_cmd.insert(onboard_cmd.end(), {"--mode", "realtime", "--stream-end-timeout-s", "0.5"});
    if (args.wbc_cpu) onboard_cmd.insert(onboard_cmd.end(), {"--wbc-cpu", std::to_string(*args.wbc_cpu)});
    if (args.share_wbc_cpu) onboard_cmd.push_back("--share-wbc-cpu");
  }
  if (args.mpc_hz) onboard_cmd.insert(onboard_cmd.end(), {"--mpc-hz", std::to_string(*args.mpc_hz)});
  for (const std::string& kv : args.planner_params) onboard_cmd.insert(onboard_cmd.end(), {"--planner-param", kv});
  for (const std::string& kv : args.map_params) onboard_cmd.insert(onboard_cmd.end(), {"--map-param", kv});
  if (args.max_iter) onboard_cmd.insert(onboard_cmd.end(), {"--max-iter", std::to_string(static_cast<int>(*args.max_iter))});
  if (args.max_speed) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", *args.max_speed);
    onboard_cmd.insert(onboard_cmd.end(), {"--max-speed", buf});
  }
  if (!args.lmtr_model.empty()) onboard_cmd.insert(onboard_cmd.end(), {"--lmtr-model", args.lmtr_model});
  if (walking && !args.artifacts.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.artifacts, ec);
    onboard_cmd.insert(onboard_cmd.end(), {"--tracking-csv", args.artifacts + "/tracking.csv", "--solver-csv",
                                           args.artifacts + "/solver.csv", "--cycle-csv", args.artifacts + "/cycles.csv"});
  }
  if (args.stop_commands_at) {
    onboard_cmd.push_back("--stop-commands-at");
    onboard_cmd.push_back(std::to_string(*args.stop_commands_at));
  }
  std::vector<std::string> sim_cmd{binPath("stride_sim"), "--scenario", args.scenario, "--duration",
                                   std::to_string(duration), "--lcm-url", url, "--initial", args.initial,
                                   "--lockstep-timeout-s", lockstep_timeout};
  if (args.seed) {
    sim_cmd.push_back("--seed");
    sim_cmd.push_back(std::to_string(*args.seed));
  }
  if (args.no_depth) sim_cmd.push_back("--no-depth");
  if (args.stop_on_fall) sim_cmd.push_back("--stop-on-fall");
  if (!args.frames.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.frames, ec);
    sim_cmd.insert(sim_cmd.end(), {"--render-dir", args.frames, "--render-every", std::to_string(args.frames_every_s)});
  }
  if (args.realtime) sim_cmd.insert(sim_cmd.end(), {"--mode", "realtime"});

  const auto wall_start = std::chrono::steady_clock::now();
  Child onboard = spawn(onboard_cmd, true);
  Child sim = spawn(sim_cmd, true);
  collect({&onboard, &sim}, args.max_wall_s);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (args.inject) {
    inject_stop.store(true);
    inject_thread.join();
  }
  if (have_logger) {
    // The recorder drains what is still queued after SIGINT (until 0.2 s without a message).
    kill(logger.pid, SIGINT);
    collect({&logger}, 30.0);
  }

  const auto sim_json = lastJsonLine(sim.out);
  const auto onb_json = lastJsonLine(onboard.out);
  const int sim_rc = WIFEXITED(sim.status) ? WEXITSTATUS(sim.status) : 128 + WTERMSIG(sim.status);
  const int onb_rc = WIFEXITED(onboard.status) ? WEXITSTATUS(onboard.status) : 128 + WTERMSIG(onboard.status);
  if (!sim_json || !onb_json || sim_rc != 0 || onb_rc != 0) {
    std::cerr << "stride_sil: run failed: stride_sim exit " << sim_rc << (sim_json ? "" : " (no summary)")
              << ", stride_onboard exit " << onb_rc << (onb_json ? "" : " (no summary)") << "\n";
    return 4;
  }
  const nlohmann::json& s = *sim_json;
  const nlohmann::json& o = *onb_json;

  nlohmann::json r;
  r["scenario"] = sc.name;
  r["gait"] = stride::scenario::gaitName(gait);
  r["mpc_hz"] = args.mpc_hz ? nlohmann::json(*args.mpc_hz) : (sc.mpc_hz ? nlohmann::json(*sc.mpc_hz) : nlohmann::json(nullptr));
  r["mpc_active"] = walking;
  r["mode"] = args.realtime ? "realtime" : "lockstep";
  const double sim_time = s.value("sim_time_s", 0.0);
  r["sim_time_s"] = sim_time;
  r["wall_time_s"] = wall;
  r["real_time_factor"] = wall > 0 ? sim_time / wall : 0.0;
  // Goal: the last waypoint or the goal; without one (stand) the start pose is the goal.
  double gx = sc.start.x, gy = sc.start.y, gyaw = sc.start.yaw_deg;
  if (sc.goal) {
    gx = sc.goal->x;
    gy = sc.goal->y;
    gyaw = sc.goal->yaw_deg;
  } else if (!sc.waypoints.empty()) {
    gx = sc.waypoints.back().pose.x;
    gy = sc.waypoints.back().pose.y;
    gyaw = sc.waypoints.back().pose.yaw_deg;
  }
  const auto& fb = s["final_base"];
  const double dyaw = std::remainder(fb.value("yaw_deg", 0.0) - gyaw, 360.0);
  const bool fell = s.value("fell", false);
  r["reached_goal"] = !fell && std::hypot(fb.value("x", 0.0) - gx, fb.value("y", 0.0) - gy) < 0.10 && std::abs(dyaw) < 10.0;
  r["goal"] = {{"x", gx}, {"y", gy}, {"yaw_deg", gyaw}, {"tolerance_m", 0.10}, {"tolerance_deg", 10.0}};
  r["fell"] = fell;
  r["fell_reason"] = s.value("fell_reason", "");
  const double distance = s.value("distance_m", 0.0);
  r["distance_m"] = distance;
  r["mean_speed_mps"] = sim_time > 0 ? distance / sim_time : 0.0;
  // From the first MPC plan (walking starts at 1.5 s + one period) to the goal first reached:
  // the walking speed, without the stand-up and the standing at the goal.
  const nlohmann::json reached_at = s.value("goal_reached_at_s", nlohmann::json(nullptr));
  const double walk_start = 1.5 + (o.contains("mpc_hz") && o["mpc_hz"].is_number() ? 1.0 / o["mpc_hz"].get<double>() : 0.0);
  r["goal_reached_at_s"] = reached_at;
  r["mean_speed_to_goal_mps"] =
      walking && reached_at.is_number() && reached_at.get<double>() > walk_start
          ? nlohmann::json(std::hypot(gx - sc.start.x, gy - sc.start.y) / (reached_at.get<double>() - walk_start))
          : nlohmann::json(nullptr);
  r["max_speed_mps"] = o.value("max_speed_mps", 0.0);
  r["base_pos_rmse_m"] = o.value("base_pos_rmse_m", 0.0);
  r["base_rot_rmse_deg"] = o.value("base_rot_rmse_deg", 0.0);
  r["base_pos_max_err_m"] = o.value("base_pos_max_err_m", 0.0);
  r["base_rot_max_err_deg"] = o.value("base_rot_max_err_deg", 0.0);
  r["tracked_from_s"] = o.value("tracked_from_s", 0.0);
  // The MPC's figures (zero for stand, which plans nothing).
  r["replans"] = o.value("replans", 0);
  r["failed_solves"] = o.value("mpc_failed_solves", 0);
  r["fallbacks"] = o.value("mpc_fallbacks", 0);
  r["solve_ms"] = o.contains("solve_ms") ? o["solve_ms"] : nlohmann::json{{"p50", 0.0}, {"p99", 0.0}, {"max", 0.0}};
  r["iterations"] = o.contains("iterations") ? o["iterations"] : nlohmann::json{{"p50", 0}, {"max", 0}};
  r["wbc_ms"] = o["wbc_ms"];
  r["wbc_qp_iterations"] = o["wbc_qp_iterations"];
  r["wbc_failed_solves"] = o.value("failed_solves", 0);
  r["wbc_fallbacks"] = o.value("fallbacks", 0);
  r["deadline_misses"] = o.value("deadline_misses", 0);
  r["trajectory_digest"] = s.value("trajectory_digest", "");
  r["command_digest"] = o.value("command_digest", "");
  r["states_rejected_by_reason"] = o["states_rejected_by_reason"];
  r["commands_rejected_by_reason"] = s["rejected_by_reason"];
  r["messages_rejected"] = o.value("states_rejected", 0) + s.value("commands_rejected", 0);
  r["watchdog_trips"] = s.value("watchdog_trips", 0);
  r["damping_ticks"] = s.value("damping_ticks", 0);
  r["pushes"] = s.value("pushes_applied", 0);
  r["max_joint_speed_last_s"] = o.value("max_joint_speed_last_s", 0.0);
  if (args.inject) {
    r["injected"] = {{"states", injector.states}, {"commands", injector.commands}};
  }
  if (args.stop_commands_at) r["stop_commands_at_s"] = *args.stop_commands_at;
  r["lcm_url"] = url;
  if (!args.log.empty()) {
    r["log"] = args.log;
    // What the recorder wrote, per channel (its own count: a check of the file, not of the run).
    const auto rec = lastJsonLine(logger.out);
    r["log_recording"] = rec ? *rec : nlohmann::json(nullptr);
  }
  r["sim"] = s;
  r["onboard"] = o;
  const std::string line = r.dump();
  if (!args.report.empty()) {
    std::ofstream f(args.report);
    if (!f) {
      std::cerr << "stride_sil: cannot write --report " << args.report << "\n";
      return 6;
    }
    f << r.dump(2) << "\n";
  }
  std::cout << line << std::endl;
  return 0;
}
