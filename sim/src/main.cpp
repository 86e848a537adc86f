// stride_sim: the MuJoCo simulator process of stride. It builds the scene of a scenario file,
// and speaks the HAL contract over LCM: robot_state_t seq n at sim time n * 2.5 ms on
// STRIDE_STATE, joint_command_t answering it on STRIDE_COMMAND.
//
//   lockstep  (default) the sim is the clock master: state n goes out, physics advances only
//             when the command with state_seq == n arrives (or the wall-clock wait times out:
//             watchdog, joint damping for that tick). Before the first command, state 0 is
//             re-sent every 100 ms so a peer that starts later still gets it.
//   realtime  free-running at 400 Hz on the steady clock with absolute deadlines; the newest
//             valid command is applied while it is fresh (--watchdog-ms), damping otherwise.
//
// The last stdout line is one JSON object with what was measured (fields: sim/README.md).

#include "renderer.hpp"
#include "simulator.hpp"

#include <stride/sim/depth_sensor.hpp>
#include <stride_lcm/depth_points_t.hpp>

#include <lcm/lcm-cpp.hpp>
#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>
#include <stride_lcm/channels.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/select.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <time.h>

namespace {

using stride::sim::CommandVerdict;
using stride::sim::Simulator;
using SteadyClock = std::chrono::steady_clock;

constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

struct Args {
  std::string scenario;
  std::string mode = "lockstep";
  std::string initial = "stand";
  std::optional<double> duration;
  std::optional<std::uint64_t> seed;
  bool noise = true;
  std::string lcm_url = kDefaultLcmUrl;
  double max_wall_s = 0.0;
  double lockstep_timeout_s = 10.0;
  double startup_timeout_s = 30.0;
  std::optional<double> tripped_timeout_s;
  double watchdog_ms = 10.0;
  double damping_kd = 3.0;
  std::string trajectory_out;
  std::string render_dir;
  double render_every_s = 0.1;
  int render_width = 640, render_height = 480;
  double camera_azimuth = 135, camera_elevation = -18, camera_distance = 2.2;
  bool stop_on_fall = false;
  bool depth = true;
  std::string save_xml;
  // Broken on purpose, for stride_hal_check's negative tests: never on a robot.
  bool debug_disable_watchdog = false;
  bool debug_freeze_seq = false;
  bool debug_accept_any_command = false;
  int rt_priority = 0;  // realtime: SCHED_FIFO for the stepping thread (0: default policy)
};

const char* kUsage =
    "usage: stride_sim --scenario FILE [options]\n"
    "  --mode lockstep|realtime    lockstep (default): step only on the command answering each state\n"
    "  --initial stand|crouch      initial pose on the terrain at the scenario's start (default stand)\n"
    "  --duration S                sim time to run (default: the scenario's duration_s)\n"
    "  --seed N                    sensor-noise seed (default: the scenario's noise.seed)\n"
    "  --no-noise                  ideal sensors even if the scenario has noise\n"
    "  --lcm-url URL               default udpm://239.255.76.67:7667?ttl=0 (memq:// only within one process)\n"
    "  --max-wall-s S              stop after S wall seconds (0 = no limit)\n"
    "  --lockstep-timeout-s S      wall wait for a command in lockstep before damping that tick (default 10)\n"
    "  --startup-timeout-s S       lockstep wait for the first command, state 0 re-sent every 0.1 s (default 30)\n"
    "  --tripped-timeout-s S       lockstep: after a watchdog trip, wait only this long per tick until a\n"
    "                              command arrives again (default: --lockstep-timeout-s)\n"
    "  --watchdog-ms MS            realtime: a command older than this -> damping (default 10)\n"
    "  --rt-priority P             realtime: SCHED_FIFO priority P for the stepping thread, like a robot\n"
    "                              driver's (default 0: the default policy; refused -> a warning)\n"
    "  --damping-kd KD             joint damping gain of MODE_DAMPING and the watchdog (default 3 N m s/rad)\n"
    "  --trajectory-out PATH       CSV of the executed base trajectory, one row per tick\n"
    "  --render-dir DIR            write PNG frames there (headless EGL, surfaceless Mesa)\n"
    "  --render-every S            sim seconds between frames (default 0.1)\n"
    "  --render-size WxH           frame size (default 640x480, at most 1280x720)\n"
    "  --camera AZ,EL,DIST         tracking camera azimuth and elevation (deg), distance (m); default 135,-18,2.2\n"
    "  --stop-on-fall              end the run when the robot falls\n"
    "  --no-depth                  do not publish the 6 Hz depth frames (STRIDE_DEPTH_FRONT/REAR)\n"
    "  --save-xml PATH             write the scene's MJCF (robot + terrain) there, e.g. for MuJoCo's viewer\n"
    "Debug switches that break the HAL contract on purpose (stride_hal_check must then fail):\n"
    "  --debug-disable-watchdog    keep applying the last command when commands stop (no damping)\n"
    "  --debug-freeze-seq          publish every state with seq 0\n"
    "  --debug-accept-any-command  skip the value checks (NaN, gains, limits) of commands\n";

[[noreturn]] void usageError(const std::string& msg) {
  std::cerr << "stride_sim: " << msg << "\n" << kUsage;
  std::exit(2);
}

double parseDouble(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) usageError(opt + ": '" + v + "' is not a number");
  if (d < lo || d > hi) usageError(opt + ": " + v + " out of range");
  return d;
}

Args parseArgs(int argc, char** argv) {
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
    } else if (opt == "--scenario") {
      a.scenario = value();
    } else if (opt == "--mode") {
      a.mode = value();
      if (a.mode != "lockstep" && a.mode != "realtime") usageError("--mode must be lockstep or realtime");
    } else if (opt == "--initial") {
      a.initial = value();
      if (a.initial != "stand" && a.initial != "crouch") usageError("--initial must be stand or crouch");
    } else if (opt == "--duration") {
      a.duration = parseDouble(opt, value(), 0.0025, 1e6);
    } else if (opt == "--seed") {
      const std::string v = value();
      char* end = nullptr;
      const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || v[0] == '-') usageError("--seed: '" + v + "' is not a non-negative integer");
      a.seed = s;
    } else if (opt == "--no-noise") {
      a.noise = false;
    } else if (opt == "--lcm-url") {
      a.lcm_url = value();
    } else if (opt == "--max-wall-s") {
      a.max_wall_s = parseDouble(opt, value(), 0.0, 1e7);
    } else if (opt == "--lockstep-timeout-s") {
      a.lockstep_timeout_s = parseDouble(opt, value(), 1e-4, 1e6);
    } else if (opt == "--startup-timeout-s") {
      a.startup_timeout_s = parseDouble(opt, value(), 1e-4, 1e6);
    } else if (opt == "--tripped-timeout-s") {
      a.tripped_timeout_s = parseDouble(opt, value(), 1e-4, 1e6);
    } else if (opt == "--watchdog-ms") {
      a.watchdog_ms = parseDouble(opt, value(), 2.5, 1e6);
    } else if (opt == "--rt-priority") {
      a.rt_priority = static_cast<int>(parseDouble(opt, value(), 0, 99));
    } else if (opt == "--damping-kd") {
      a.damping_kd = parseDouble(opt, value(), 0.0, 1000.0);
    } else if (opt == "--trajectory-out") {
      a.trajectory_out = value();
    } else if (opt == "--render-dir") {
      a.render_dir = value();
    } else if (opt == "--render-every") {
      a.render_every_s = parseDouble(opt, value(), 0.0025, 1e6);
    } else if (opt == "--render-size") {
      const std::string v = value();
      int w = 0, h = 0;
      char tail = 0;
      if (std::sscanf(v.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 1280 || h > 720)
        usageError("--render-size: '" + v + "' is not WxH within 16x16..1280x720");
      a.render_width = w;
      a.render_height = h;
    } else if (opt == "--camera") {
      const std::string v = value();
      char tail = 0;
      if (std::sscanf(v.c_str(), "%lf,%lf,%lf%c", &a.camera_azimuth, &a.camera_elevation, &a.camera_distance, &tail) !=
              3 ||
          !(a.camera_distance > 0.1 && a.camera_distance < 100) || std::abs(a.camera_elevation) > 90)
        usageError("--camera: '" + v + "' is not AZ,EL,DIST (deg, deg within +-90, m)");
    } else if (opt == "--stop-on-fall") {
      a.stop_on_fall = true;
    } else if (opt == "--no-depth") {
      a.depth = false;
    } else if (opt == "--save-xml") {
      a.save_xml = value();
    } else if (opt == "--debug-disable-watchdog") {
      a.debug_disable_watchdog = true;
    } else if (opt == "--debug-freeze-seq") {
      a.debug_freeze_seq = true;
    } else if (opt == "--debug-accept-any-command") {
      a.debug_accept_any_command = true;
    } else {
      usageError("unknown option '" + opt + "'");
    }
  }
  if (a.scenario.empty()) usageError("--scenario FILE is required");
  return a;
}

// Receives commands and hands them to the simulator with the window of state seqs it may answer.
struct CommandInbox {
  Simulator* sim = nullptr;
  std::int64_t min_state_seq = 0, max_state_seq = 0;
  bool accepted_now = false;  // set when a command was accepted since the last reset
  SteadyClock::time_point last_accept_wall{};
  std::int64_t accepted = 0;
  std::map<std::string, std::int64_t> rejected;

  // Raw subscription: a message that does not decode is counted (lcm-cpp's typed one only prints).
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    stride_lcm::joint_command_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++rejected["malformed"];
      return;
    }
    const stride_lcm::joint_command_t* cmd = &msg;
    const CommandVerdict v = sim->accept(*cmd, min_state_seq, max_state_seq);
    if (v == CommandVerdict::Accepted) {
      ++accepted;
      accepted_now = true;
      last_accept_wall = SteadyClock::now();
    } else {
      ++rejected[stride::sim::verdictName(v)];
    }
  }
};

class TrajectoryWriter {
 public:
  explicit TrajectoryWriter(const std::string& path) {
    if (path.empty()) return;
    out_.open(path);
    if (!out_) throw std::runtime_error("cannot write --trajectory-out " + path);
    out_ << "t,seq,x,y,z,qw,qx,qy,qz,roll_deg,pitch_deg,yaw_deg,vx,vy,vz,wx,wy,wz\n";
    out_.precision(9);
  }
  void add(const stride_lcm::robot_state_t& s) {
    if (!out_.is_open()) return;
    double r = 0, p = 0, y = 0;
    stride::sim::rollPitchYaw(s.base_quat, &r, &p, &y);
    const double k = 180.0 / M_PI;
    out_ << static_cast<double>(s.utime) * 1e-6 << "," << s.seq << "," << s.base_pos[0] << "," << s.base_pos[1] << ","
         << s.base_pos[2] << "," << s.base_quat[0] << "," << s.base_quat[1] << "," << s.base_quat[2] << ","
         << s.base_quat[3] << "," << r * k << "," << p * k << "," << y * k << "," << s.base_lin_vel[0] << ","
         << s.base_lin_vel[1] << "," << s.base_lin_vel[2] << "," << s.base_ang_vel[0] << "," << s.base_ang_vel[1]
         << "," << s.base_ang_vel[2] << "\n";
  }

 private:
  std::ofstream out_;
};

// The two depth cameras at 6 Hz of sim time: the front one captures at tick n when floor(6 n / 400)
// steps (integer arithmetic: the same ticks on every run), the rear one a tick later; frames are
// stamped with the sim time of their tick. Lockstep: captured in line, before the tick's state.
// Realtime: a worker thread casts the rays of both cameras on a snapshot of qpos taken at the
// front's tick (its own mjData), so a 30-40 ms capture on heavy terrain does not break the 2.5 ms
// deadlines; a capture still running when the next is due makes that one skipped (counted).
class DepthPublisher {
 public:
  DepthPublisher(const Simulator& sim, lcm::LCM* lcm, std::uint64_t seed, bool noisy, bool async)
      : sim_(sim), lcm_(lcm), faults_(sim.scenario().faults) {
    for (auto config : {stride::sim::frontDepthSensor(), stride::sim::rearDepthSensor()}) {
      if (!noisy) {
        config.noise_per_m2 = 0.0;
        config.dropout_probability = 0.0;
      }
      rate_hz_ = config.rate_hz;
      sensors_.emplace_back(config, seed * 2654435761ull + sensors_.size() + 1);
    }
    msg_.resize(sensors_.size());
    seq_.assign(sensors_.size(), 0);
    if (async) {
      snapshot_ = sim.model().makeData();
      worker_ = std::thread([this] { work(); });
    }
  }
  ~DepthPublisher() { stop(); }

  // Joins the realtime worker (a capture in flight finishes and is counted).
  void stop() {
    if (worker_.joinable()) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        quit_ = true;
      }
      wake_.notify_one();
      worker_.join();
    }
  }

  void publishIfDue() {
    const std::int64_t n = sim_.seq();
    const auto per_s = static_cast<std::int64_t>(std::llround(1.0 / sim_.period()));
    const auto rate = static_cast<std::int64_t>(std::llround(rate_hz_));
    for (size_t k = 0; k < sensors_.size(); ++k) {
      // Camera k runs k ticks behind the first, so one tick never carries two captures.
      const std::int64_t nk = n - static_cast<std::int64_t>(k);
      if (nk < 0 || (nk != 0 && (nk * rate) / per_s == ((nk - 1) * rate) / per_s)) continue;
      if (!worker_.joinable()) {
        captureAndPublish(k, sim_.data(), sim_.state().utime);
        continue;
      }
      if (k != 0) continue;  // realtime: one job captures both cameras on the front's tick
      std::lock_guard<std::mutex> lock(mutex_);
      if (job_pending_ || job_running_) {
        ++skipped_;
        continue;
      }
      const mjModel* m = sim_.model().model();
      std::copy(sim_.data()->qpos, sim_.data()->qpos + m->nq, snapshot_->qpos);
      job_utime_ = sim_.state().utime;
      job_pending_ = true;
      wake_.notify_one();
    }
  }

  std::int64_t published() const { return published_.load(); }
  std::int64_t dropped() const { return dropped_.load(); }
  std::int64_t offsetFrames() const { return offset_frames_.load(); }
  std::int64_t skipped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return skipped_;
  }

 private:
  void work() {
    pthread_setname_np(pthread_self(), "sim-depth");
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return quit_ || job_pending_; });
      if (quit_) return;
      job_pending_ = false;
      job_running_ = true;
      const std::int64_t utime = job_utime_;
      lock.unlock();
      mj_kinematics(sim_.model().model(), snapshot_.get());
      for (size_t k = 0; k < sensors_.size(); ++k) captureAndPublish(k, snapshot_.get(), utime);
      lock.lock();
      job_running_ = false;
    }
  }

  void captureAndPublish(size_t k, const mjData* d, std::int64_t utime) {
    // Fault injection: no frames at all inside a dropout window (the sensor or its link is down).
    const double t = static_cast<double>(utime) * 1e-6;
    for (const auto& w : faults_.depth_dropouts)
      if (w.contains(t)) {
        ++dropped_;
        return;
      }
    sensors_[k].capture(sim_.model().model(), const_cast<mjData*>(d), sim_.model().index(), &frame_);
    if (faults_.terrain_offset_m != 0.0) {
      // Perceived terrain = true terrain + offset: every point moved by the world-z offset,
      // expressed in the sensor frame (the published pose stays the true one).
      const Eigen::Vector3d shift =
          frame_.sensor_orientation.conjugate() * Eigen::Vector3d(0.0, 0.0, faults_.terrain_offset_m);
      const Eigen::Vector3f shift_f = shift.cast<float>();
      for (auto& p : frame_.points)
        if (std::isfinite(p.x())) p += shift_f;
      ++offset_frames_;
    }
    stride_lcm::depth_points_t& m = msg_[k];
    m.utime = utime;
    m.seq = seq_[k]++;
    m.sensor_name = sensors_[k].config().name;
    const auto& p = frame_.sensor_position;
    const auto& q = frame_.sensor_orientation;
    m.sensor_pos[0] = p.x();
    m.sensor_pos[1] = p.y();
    m.sensor_pos[2] = p.z();
    m.sensor_quat[0] = q.w();
    m.sensor_quat[1] = q.x();
    m.sensor_quat[2] = q.y();
    m.sensor_quat[3] = q.z();
    m.n_points = static_cast<std::int32_t>(frame_.points.size());
    m.points.resize(frame_.points.size());
    for (size_t i = 0; i < frame_.points.size(); ++i)
      m.points[i] = {frame_.points[i].x(), frame_.points[i].y(), frame_.points[i].z()};
    lcm_->publish(k == 0 ? stride_lcm::channels::kDepthFront : stride_lcm::channels::kDepthRear, &m);
    ++published_;
  }

  const Simulator& sim_;
  lcm::LCM* lcm_;
  std::vector<stride::sim::DepthSensor> sensors_;
  std::vector<stride_lcm::depth_points_t> msg_;
  std::vector<std::int64_t> seq_;
  stride::sim::DepthFrame frame_;
  double rate_hz_ = 6.0;
  std::atomic<std::int64_t> published_{0};
  const stride::scenario::Faults& faults_;
  std::atomic<std::int64_t> dropped_{0}, offset_frames_{0};
  // Realtime worker.
  stride::robot::MjDataPtr snapshot_;
  std::thread worker_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool quit_ = false, job_pending_ = false, job_running_ = false;
  std::int64_t job_utime_ = 0;
  std::int64_t skipped_ = 0;
};

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// Waits until the LCM socket is readable or the absolute deadline passes; handles one message if any.
void handleUntil(lcm::LCM& lcm, SteadyClock::time_point deadline) {
  for (;;) {
    const auto now = SteadyClock::now();
    if (now >= deadline) return;
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(deadline - now).count();
    fd_set fds;
    FD_ZERO(&fds);
    const int fd = lcm.getFileno();
    FD_SET(fd, &fds);
    timeval tv{static_cast<time_t>(us / 1000000), static_cast<suseconds_t>(us % 1000000)};
    const int r = select(fd + 1, &fds, nullptr, nullptr, &tv);
    if (r > 0) {
      lcm.handle();
      return;
    }
    if (r < 0 && errno != EINTR) throw std::runtime_error("select on the LCM socket failed");
    if (g_stop) return;
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);

  stride::scenario::Scenario scenario;
  try {
    scenario = stride::scenario::loadScenarioFile(args.scenario);
  } catch (const std::exception& e) {
    std::cerr << "stride_sim: " << e.what() << "\n";
    return 3;
  }
  const double duration = args.duration ? *args.duration : scenario.duration_s;

  try {
    const auto description =
        stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath());
    stride::sim::SimOptions options;
    options.initial = args.initial == "crouch" ? stride::sim::InitialPose::Crouch : stride::sim::InitialPose::Stand;
    options.noise = args.noise;
    options.seed = args.seed;
    options.damping_kd = args.damping_kd;
    options.debug_skip_value_checks = args.debug_accept_any_command;
    if (args.debug_disable_watchdog || args.debug_freeze_seq || args.debug_accept_any_command)
      std::cerr << "stride_sim: WARNING: a --debug-* switch breaks the HAL contract on purpose\n";
    Simulator sim(description, scenario, options);
    const stride::scenario::Faults& faults = scenario.faults;
    const int delay_ticks = static_cast<int>(std::lround(faults.command_delay_ms * 1e-3 / sim.period()));
    sim.setCommandDelayTicks(delay_ticks);
    // One draw per tick in tick order: the same states are dropped on every run of a scenario.
    stride::scenario::Rng drop_rng(faults.seed * 0x9E3779B97F4A7C15ull + 0x5eed);
    std::int64_t states_dropped = 0;
    bool current_dropped = false;
    if (!args.save_xml.empty()) {
      std::ofstream xml(args.save_xml);
      if (!(xml << sim.model().xml())) throw std::runtime_error("cannot write --save-xml " + args.save_xml);
    }

    // Real time: LCM's receive thread (started by the first subscribe) inherits the stepping
    // priority; at the default policy it waited behind other work and commands arrived late.
    int old_policy = 0;
    sched_param old_param{};
    bool raised = false;
    if (args.mode == "realtime" && args.rt_priority > 0 && pthread_getschedparam(pthread_self(), &old_policy, &old_param) == 0) {
      sched_param sp{};
      sp.sched_priority = args.rt_priority;
      raised = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    }
    pthread_setname_np(pthread_self(), "sim-lcm-rx");  // inherited by LCM's receive thread
    lcm::LCM lcm(args.lcm_url);
    if (!lcm.good()) throw std::runtime_error("LCM could not start on '" + args.lcm_url + "'");
    CommandInbox inbox;
    inbox.sim = &sim;
    lcm.subscribe(stride_lcm::channels::kCommand, &CommandInbox::onCommand, &inbox);
    if (raised) pthread_setschedparam(pthread_self(), old_policy, &old_param);
    pthread_setname_np(pthread_self(), "sim-step");

    TrajectoryWriter trajectory(args.trajectory_out);
    std::unique_ptr<stride::sim::Renderer> renderer;
    std::int64_t render_ticks = 0;
    int frames = 0;
    if (!args.render_dir.empty()) {
      std::filesystem::create_directories(args.render_dir);
      renderer = std::make_unique<stride::sim::Renderer>(sim.model().model(), args.render_width, args.render_height,
                                                         sim.model().index().base_body, args.camera_azimuth,
                                                         args.camera_elevation, args.camera_distance);
      render_ticks = std::max<std::int64_t>(1, std::llround(args.render_every_s / sim.period()));
    }
    auto renderIfDue = [&]() {
      if (!renderer || sim.seq() % render_ticks != 0) return;
      char name[64];
      std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(sim.seq()));
      renderer->renderPng(sim.data(), (std::filesystem::path(args.render_dir) / name).string());
      ++frames;
    };

    const std::int64_t total_ticks = std::llround(duration / sim.period());
    const auto wall_start = SteadyClock::now();
    auto wallLimitHit = [&]() {
      return args.max_wall_s > 0 &&
             std::chrono::duration<double>(SteadyClock::now() - wall_start).count() > args.max_wall_s;
    };
    std::int64_t watchdog_trips = 0, damping_ticks = 0, overruns = 0;
    std::int64_t handshake_resends = 0;  // state 0 sent again until the runtime answers (lockstep)
    std::string stop_reason = "duration";
    bool had_fresh = false;

    std::unique_ptr<DepthPublisher> depth;
    if (args.depth)
      depth = std::make_unique<DepthPublisher>(sim, &lcm, args.seed ? *args.seed : scenario.noise.seed,
                                               args.noise && scenario.noise.enabled, args.mode == "realtime");
    // The first sim time the base stands within the goal tolerance (0.10 m, 10 deg) of the final
    // goal: "reached" in time, for speeds that leave out standing at the goal.
    const auto final_goal = stride::scenario::finalGoal(scenario);
    double goal_reached_at = -1.0;
    auto trackGoal = [&]() {
      if (!final_goal || goal_reached_at >= 0.0) return;
      const auto& b = sim.state();
      const double w = b.base_quat[0], x = b.base_quat[1], y = b.base_quat[2], z = b.base_quat[3];
      const double yaw_deg = std::atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * 180 / M_PI;
      if (std::hypot(b.base_pos[0] - final_goal->x, b.base_pos[1] - final_goal->y) < 0.10 &&
          std::abs(std::remainder(yaw_deg - final_goal->yaw_deg, 360.0)) < 10.0)
        goal_reached_at = sim.simTime();
    };
    // Depth of tick n goes out before state n: a runtime that fuses on state time has it in time.
    // Lockstep: tick 0's depth waits for the handshake, so a runtime still starting up when the
    // first state goes out does not miss it in some runs and fuse it in others.
    bool depth_after_handshake = args.mode == "lockstep";
    auto publishState = [&]() {
      trackGoal();
      if (depth && !depth_after_handshake) depth->publishIfDue();
      // Fault injection: a dropped state is not published (state 0 always is: the handshake).
      current_dropped = faults.state_drop > 0.0 && sim.seq() > 0 && drop_rng.uniform01() < faults.state_drop;
      if (current_dropped) {
        ++states_dropped;
      } else if (args.debug_freeze_seq) {
        stride_lcm::robot_state_t frozen = sim.state();
        frozen.seq = 0;
        lcm.publish(stride_lcm::channels::kState, &frozen);
      } else {
        lcm.publish(stride_lcm::channels::kState, &sim.state());
      }
      trajectory.add(sim.state());
      renderIfDue();
    };
    publishState();

    if (args.mode == "lockstep") {
      bool first = true, tripped = false;
      while (sim.seq() < total_ticks) {
        if (g_stop) { stop_reason = "signal"; break; }
        if (wallLimitHit()) { stop_reason = "max_wall"; break; }
        if (args.stop_on_fall && sim.fall().fell) { stop_reason = "fell"; break; }
        inbox.min_state_seq = inbox.max_state_seq = sim.seq();
        inbox.accepted_now = false;
        if (current_dropped) {
          // Nobody can answer a state that never arrived: the drive keeps the last command for
          // this tick (no watchdog trip), like a lost datagram on a robot.
          if (sim.dampingHeld()) ++damping_ticks;
          first = false;
          sim.tick();
          publishState();
          continue;
        }
        const auto wait_start = SteadyClock::now();
        // A peer that went silent is not waited for at full length on every tick.
        const double timeout = first     ? args.startup_timeout_s
                               : tripped ? args.tripped_timeout_s.value_or(args.lockstep_timeout_s)
                                         : args.lockstep_timeout_s;
        const auto deadline = wait_start + std::chrono::duration_cast<SteadyClock::duration>(
                                               std::chrono::duration<double>(timeout));
        auto resend = wait_start + std::chrono::milliseconds(100);
        while (!inbox.accepted_now && !g_stop && SteadyClock::now() < deadline) {
          handleUntil(lcm, std::min(deadline, first ? resend : deadline));
          if (wallLimitHit()) break;
          if (first && !inbox.accepted_now && SteadyClock::now() >= resend) {
            lcm.publish(stride_lcm::channels::kState, &sim.state());
            resend += std::chrono::milliseconds(100);
            ++handshake_resends;
          }
        }
        if (g_stop) { stop_reason = "signal"; break; }
        if (!inbox.accepted_now) {
          if (wallLimitHit()) { stop_reason = "max_wall"; break; }
          ++watchdog_trips;
          if (!args.debug_disable_watchdog) sim.holdDamping();
        }
        tripped = !inbox.accepted_now;
        if (sim.dampingHeld()) ++damping_ticks;
        if (first && depth_after_handshake) {
          depth_after_handshake = false;
          if (depth) depth->publishIfDue();  // still tick 0: before state 1, as for every later tick
        }
        first = false;
        sim.tick();
        publishState();
      }
    } else {
      // Realtime: releases on an absolute grid of the steady clock (the LCM socket is served
      // with select() until each release).
      const auto period = std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(sim.period()));
      const auto watchdog = std::chrono::duration_cast<SteadyClock::duration>(
          std::chrono::duration<double>(args.watchdog_ms * 1e-3));
      const std::int64_t window = std::max<std::int64_t>(0, std::llround(args.watchdog_ms * 1e-3 / sim.period()));
      if (args.rt_priority > 0) {
        sched_param sp{};
        sp.sched_priority = args.rt_priority;
        const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
        if (err != 0)
          std::cerr << "stride_sim: SCHED_FIFO priority " << args.rt_priority << " not permitted (" << std::strerror(err)
                    << "); stepping with the default policy\n";
      }
      auto deadline = SteadyClock::now() + period;
      while (sim.seq() < total_ticks) {
        if (g_stop) { stop_reason = "signal"; break; }
        if (wallLimitHit()) { stop_reason = "max_wall"; break; }
        if (args.stop_on_fall && sim.fall().fell) { stop_reason = "fell"; break; }
        inbox.min_state_seq = sim.seq() - window;
        inbox.max_state_seq = sim.seq();
        while (!g_stop && SteadyClock::now() < deadline) handleUntil(lcm, deadline);
        const auto now = SteadyClock::now();
        const bool fresh = inbox.accepted > 0 && now - inbox.last_accept_wall <= watchdog;
        if (!fresh) {
          if (had_fresh) ++watchdog_trips;
          if (!args.debug_disable_watchdog || inbox.accepted == 0) sim.holdDamping();
        }
        had_fresh = fresh;
        if (sim.dampingHeld()) ++damping_ticks;
        sim.tick();
        publishState();
        // A tick that ends after the next release is an overrun; more than a period late, the
        // grid is re-anchored (skip ahead) rather than bursting ticks to catch up.
        deadline += period;
        const auto end = SteadyClock::now();
        if (end > deadline) {
          ++overruns;
          if (end > deadline + period) deadline = end;
        }
      }
    }

    const double wall = std::chrono::duration<double>(SteadyClock::now() - wall_start).count();
    const auto& st = sim.state();
    double roll = 0, pitch = 0, yaw = 0;
    stride::sim::rollPitchYaw(st.base_quat, &roll, &pitch, &yaw);
    std::int64_t rejected_total = 0;
    nlohmann::json by_reason = nlohmann::json::object();
    for (const char* r : {"malformed", "wrong_state_seq", "out_of_order", "non_finite", "bad_mode", "bad_gain",
                          "out_of_limits", "seq_jump"}) {
      const auto it = inbox.rejected.find(r);
      const std::int64_t n = it == inbox.rejected.end() ? 0 : it->second;
      by_reason[r] = n;
      rejected_total += n;
    }
    nlohmann::json j;
    j["scenario"] = scenario.name;
    j["mode"] = args.mode;
    j["initial"] = args.initial;
    j["sim_time_s"] = sim.simTime();
    j["wall_time_s"] = wall;
    j["real_time_factor"] = wall > 0 ? sim.simTime() / wall : 0.0;
    j["ticks"] = sim.seq();
    j["completed"] = stop_reason == "duration";
    j["stop_reason"] = stop_reason;
    j["commands_accepted"] = inbox.accepted;
    j["commands_rejected"] = rejected_total;
    j["rejected_by_reason"] = by_reason;
    j["watchdog_trips"] = watchdog_trips;
    j["handshake_resends"] = handshake_resends;
    j["damping_ticks"] = damping_ticks;
    j["overruns"] = overruns;
    j["pushes_applied"] = sim.pushesApplied();
    j["fell"] = sim.fall().fell;
    j["fell_reason"] = sim.fall().reason;
    j["fell_time_s"] = sim.fall().fell ? nlohmann::json(sim.fall().time_s) : nlohmann::json(nullptr);
    if (!sim.fall().contact_with.empty()) {
      const double* p = sim.fall().contact_pos;
      j["fell_contact"] = {{"with", sim.fall().contact_with}, {"pos", {p[0], p[1], p[2]}}};
    }
    j["final_base"] = {{"x", st.base_pos[0]}, {"y", st.base_pos[1]}, {"z", st.base_pos[2]}, {"yaw_deg", yaw * 180 / M_PI}};
    j["distance_m"] = std::hypot(st.base_pos[0] - scenario.start.x, st.base_pos[1] - scenario.start.y);
    // How far the final base is from where the scenario wants it (null without a goal).
    if (const auto goal = stride::scenario::finalGoal(scenario)) {
      j["goal_distance_m"] = std::hypot(st.base_pos[0] - goal->x, st.base_pos[1] - goal->y);
      j["goal_yaw_error_deg"] = std::remainder(yaw * 180 / M_PI - goal->yaw_deg, 360.0);
      j["goal_reached_at_s"] = goal_reached_at >= 0.0 ? nlohmann::json(goal_reached_at) : nlohmann::json(nullptr);
    } else {
      j["goal_distance_m"] = nullptr;
      j["goal_yaw_error_deg"] = nullptr;
    }
    j["noise"] = args.noise && scenario.noise.enabled;
    j["frames_rendered"] = frames;
    if (depth) depth->stop();
    const std::int64_t depth_frames = depth ? depth->published() : 0;
    const std::int64_t depth_skipped = depth ? depth->skipped() : 0;
    j["depth_frames"] = depth_frames;  // front + rear
    j["depth_skipped"] = depth_skipped;
    if (renderer) j["render_backend"] = renderer->backend();
    j["trajectory_digest"] = hex64(sim.digest());
    // What the scenario's faults block injected (solver failures are the MPC runtime's).
    j["faults"] = {{"enabled", faults.enabled},
                   {"state_drop", faults.state_drop},
                   {"states_dropped", states_dropped},
                   {"states_total", sim.seq() + 1},
                   {"command_delay_ms", faults.command_delay_ms},
                   {"command_delay_ticks", delay_ticks},
                   {"commands_delayed", sim.commandsDelayed()},
                   {"depth_dropout_windows", faults.depth_dropouts.size()},
                   {"depth_frames_dropped", depth ? depth->dropped() : 0},
                   {"terrain_offset_m", faults.terrain_offset_m},
                   {"depth_frames_offset", depth ? depth->offsetFrames() : 0},
                   {"solver_failures_scheduled", faults.solver_failures.size()}};
    std::cout << j.dump() << std::endl;
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "stride_sim: " << e.what() << "\n";
    return 4;
  }
}
