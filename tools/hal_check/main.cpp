// stride_hal_check: conformance check of a robot-side HAL peer (stride_sim, or a driver on a real
// robot) through the LCM contract alone. It plays the runtime's part: listens to the peer's
// states, answers them with commands (valid, invalid on purpose, none), and checks what the
// peer does. Each rule is reported pass / fail / skip with what was expected and measured, as one
// JSON object (last stdout line, and --json PATH). docs/hal_check.md lists the rules.
//
// Modes: realtime (any peer: rates, sequence numbers, timestamps, command checks, watchdog),
// lockstep (a simulator that steps only on the command answering each state: the handshake and
// the same command checks). auto (default) tells them apart by listening 0.3 s without answering.
#include <stride/robot/robot_description.hpp>
#include <stride/runtime/lcm_decode.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

using nlohmann::json;
using WallClock = std::chrono::steady_clock;

namespace {

constexpr int kJoints = 12;
constexpr double kPeriodUs = stride_lcm::channels::kControlPeriodS * 1e6;

struct Args {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string peer;      // shell command starting the peer (" --lcm-url URL" appended)
  std::string peer_log;  // the peer's stdout/stderr go here (default /dev/null)
  std::string mode = "auto";
  std::string json_path;
  double startup_timeout_s = 15.0;
  double watchdog_max_ms = 100.0;
  double rate_hz = 1.0 / stride_lcm::channels::kControlPeriodS;
  double rate_tolerance = 0.10;
  double max_lost_fraction = 0.01;
  double interarrival_p99_max_ms = 10.0;
  double lockstep_watchdog_s = 0.0;  // > 0: also check the lockstep watchdog (peer's timeout)
  double kp = 300.0, kd = 8.0;
  double torque_tolerance = 1.0;  // N m: a command's feed-forward torque as reported back
  double pd_tolerance = 3.0;      // N m: joint_tau against the drive law (p99)
};

const char* kUsage =
    "usage: stride_hal_check [options]\n"
    "  --lcm-url URL               the peer's LCM URL (default udpm://239.255.76.67:7667?ttl=0)\n"
    "  --peer CMD                  start the peer with this shell command (\" --lcm-url 'URL'\" appended)\n"
    "                              and stop it (SIGTERM) at the end; else the peer must be running\n"
    "  --peer-log PATH             the started peer's stdout and stderr (default /dev/null)\n"
    "  --mode auto|realtime|lockstep  (default auto: a peer that does not advance unanswered is lockstep)\n"
    "  --json PATH                 also write the report there\n"
    "  --startup-timeout-s S       wait for the first state (default 15)\n"
    "  --watchdog-max-ms MS        commands stop -> damping within this (default 100)\n"
    "  --rate-hz F                 expected state rate in real time (default 400)\n"
    "  --rate-tolerance X          relative (default 0.10)\n"
    "  --max-lost-fraction X       state seq gaps allowed in real time (default 0.01)\n"
    "  --interarrival-p99-max-ms MS   (default 10)\n"
    "  --lockstep-watchdog-s S     lockstep: the peer's command timeout; checks damping after it (default: not checked)\n"
    "  --kp KP --kd KD             gains of the posture-holding commands (default 300, 8)\n"
    "  --torque-tolerance NM       reported vs commanded feed-forward torque (default 1.0)\n"
    "  --pd-tolerance NM           reported torque vs the drive law on PD commands, in 95% of states (default 3.0)\n"
    "Exit: 0 every rule passed (or was skipped), 1 a rule failed, 2 bad arguments.\n";

[[noreturn]] void usageError(const std::string& msg) {
  std::cerr << "stride_hal_check: " << msg << "\n" << kUsage;
  std::exit(2);
}

double number(const std::string& opt, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) usageError(opt + ": '" + v + "' is not a number");
  if (d < lo || d > hi) usageError(opt + ": " + v + " is out of range");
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
    } else if (opt == "--lcm-url") a.lcm_url = value();
    else if (opt == "--peer") a.peer = value();
    else if (opt == "--peer-log") a.peer_log = value();
    else if (opt == "--mode") {
      a.mode = value();
      if (a.mode != "auto" && a.mode != "realtime" && a.mode != "lockstep") usageError("--mode must be auto, realtime or lockstep");
    } else if (opt == "--json") a.json_path = value();
    else if (opt == "--startup-timeout-s") a.startup_timeout_s = number(opt, value(), 0.1, 3600);
    else if (opt == "--watchdog-max-ms") a.watchdog_max_ms = number(opt, value(), 1, 10000);
    else if (opt == "--rate-hz") a.rate_hz = number(opt, value(), 1, 100000);
    else if (opt == "--rate-tolerance") a.rate_tolerance = number(opt, value(), 0, 1);
    else if (opt == "--max-lost-fraction") a.max_lost_fraction = number(opt, value(), 0, 1);
    else if (opt == "--interarrival-p99-max-ms") a.interarrival_p99_max_ms = number(opt, value(), 0.01, 10000);
    else if (opt == "--lockstep-watchdog-s") a.lockstep_watchdog_s = number(opt, value(), 0.001, 60);
    else if (opt == "--kp") a.kp = number(opt, value(), 0, 1000);
    else if (opt == "--kd") a.kd = number(opt, value(), 0, 100);
    else if (opt == "--torque-tolerance") a.torque_tolerance = number(opt, value(), 0.001, 20);
    else if (opt == "--pd-tolerance") a.pd_tolerance = number(opt, value(), 0.001, 100);
    else usageError("unknown option '" + opt + "'");
  }
  return a;
}

// ---- the report -------------------------------------------------------------------------------

struct Report {
  json rules = json::array();
  std::vector<std::string> failed;
  void add(const std::string& name, bool pass, json expected, json measured, const std::string& detail = "") {
    rules.push_back({{"name", name}, {"status", pass ? "pass" : "fail"}, {"expected", std::move(expected)},
                     {"measured", std::move(measured)}, {"detail", detail}});
    if (!pass) failed.push_back(name);
  }
  void skip(const std::string& name, const std::string& why) {
    rules.push_back({{"name", name}, {"status", "skip"}, {"expected", nullptr}, {"measured", nullptr}, {"detail", why}});
  }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(v.size() - 1, k)];
}

// ---- the runtime side -------------------------------------------------------------------------

// What the checker answers each state with (real time: in the state callback).
enum class Policy { Silent, Hold, Pattern, Damping, HoldPlusInvalid };
enum class Invalid { NaN, Inf, TorqueLimit, NegativeGain, OutOfOrder, FutureStateSeq };
const char* invalidRule(Invalid k) {
  switch (k) {
    case Invalid::NaN: return "command.nan_rejected";
    case Invalid::Inf: return "command.inf_rejected";
    case Invalid::TorqueLimit: return "command.torque_limit_rejected";
    case Invalid::NegativeGain: return "command.negative_gain_rejected";
    case Invalid::OutOfOrder: return "command.out_of_order_rejected";
    case Invalid::FutureStateSeq: return "command.wrong_state_seq_rejected";
  }
  return "?";
}
const char* invalidWhat(Invalid k) {
  switch (k) {
    case Invalid::NaN: return "q_des[0] = NaN";
    case Invalid::Inf: return "tau_ff[0] = +Inf";
    case Invalid::TorqueLimit: return "tau_ff[0] = 10 x the joint torque limit";
    case Invalid::NegativeGain: return "kd[0] = -1";
    case Invalid::OutOfOrder: return "seq below the last valid command's";
    case Invalid::FutureStateSeq: return "state_seq 1000 ahead of the newest state";
  }
  return "?";
}
constexpr Invalid kInvalidKinds[] = {Invalid::NaN,          Invalid::Inf,        Invalid::TorqueLimit,
                                     Invalid::NegativeGain, Invalid::OutOfOrder, Invalid::FutureStateSeq};

struct Sample {
  stride_lcm::robot_state_t s;
  double wall_s;  // since the checker started
  std::string phase;
};

class Checker {
 public:
  Checker(const Args& args, lcm::LCM* lcm) : args_(args), lcm_(lcm) {
    const auto d = stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath());
    q_nominal_ = d.nominalJoints();
    for (int i = 0; i < kJoints; ++i) torque_limit_[i] = d.leg(i / 3).limits[static_cast<size_t>(i % 3)].effort;
    lcm_->subscribe(stride_lcm::channels::kState, &Checker::onState, this);
    lcm_->subscribe(stride_lcm::channels::kDepthFront, &Checker::onDepth, this);
    lcm_->subscribe(stride_lcm::channels::kDepthRear, &Checker::onDepth, this);
    t0_ = WallClock::now();
  }

  double now() const { return std::chrono::duration<double>(WallClock::now() - t0_).count(); }

  // Serves LCM until `until` (checker time) or pred() holds.
  template <typename Pred>
  bool pumpUntil(double until, Pred pred) {
    while (!pred()) {
      const double left = until - now();
      if (left <= 0) return false;
      if (lcm_->handleTimeout(std::max(1, static_cast<int>(std::ceil(left * 1000)))) < 0) throw std::runtime_error("LCM handle failed");
    }
    return true;
  }
  void pumpFor(double s) {
    const double until = now() + s;
    pumpUntil(until, [] { return false; });
  }

  // The pattern torque: distinct per joint, well inside the limits, never what damping or a
  // posture hold produce on all joints at once.
  double patternTau(int i) const { return (i % 2 ? -1.0 : 1.0) * (6.0 + 0.5 * i); }
  stride_lcm::joint_command_t hold(std::int64_t state_seq) {
    stride_lcm::joint_command_t c{};
    c.utime = static_cast<std::int64_t>(now() * 1e6);
    c.seq = ++cmd_seq_;
    c.state_seq = state_seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int i = 0; i < kJoints; ++i) {
      c.q_des[i] = q_nominal_[i];
      c.kp[i] = args_.kp;
      c.kd[i] = args_.kd;
    }
    return c;
  }
  stride_lcm::joint_command_t pattern(std::int64_t state_seq) {
    stride_lcm::joint_command_t c = hold(state_seq);
    for (int i = 0; i < kJoints; ++i) {
      c.kp[i] = c.kd[i] = 0.0;
      c.tau_ff[i] = patternTau(i);
    }
    return c;
  }
  stride_lcm::joint_command_t damping(std::int64_t state_seq) {
    stride_lcm::joint_command_t c = hold(state_seq);
    c.mode = stride_lcm::joint_command_t::MODE_DAMPING;
    for (int i = 0; i < kJoints; ++i) {
      c.kp[i] = 0.0;
      c.kd[i] = 3.0;
    }
    return c;
  }
  // The pattern command made invalid in one way (joint 0 carries the fault, 1..11 the pattern).
  stride_lcm::joint_command_t invalid(Invalid k, std::int64_t state_seq) {
    stride_lcm::joint_command_t c = pattern(state_seq);
    switch (k) {
      case Invalid::NaN: c.q_des[0] = std::nan(""); break;
      case Invalid::Inf: c.tau_ff[0] = INFINITY; break;
      case Invalid::TorqueLimit: c.tau_ff[0] = 10.0 * torque_limit_[0]; break;
      case Invalid::NegativeGain: c.kd[0] = -1.0; break;
      case Invalid::OutOfOrder: c.seq = last_valid_seq_; break;  // not above the last valid command's
      case Invalid::FutureStateSeq: c.state_seq = state_seq + 1000; break;
    }
    return c;
  }
  // valid: a command the peer must accept (its seq is the one an out-of-order command reuses).
  void send(const stride_lcm::joint_command_t& c, bool valid = true) {
    lcm_->publish(stride_lcm::channels::kCommand, &c);
    ++commands_sent_;
    last_command_wall_ = now();
    if (valid) last_valid_seq_ = c.seq;
  }
  void answer(std::int64_t state_seq) {
    switch (policy_) {
      case Policy::Silent: return;
      case Policy::Hold: send(hold(state_seq)); return;
      case Policy::Pattern: send(pattern(state_seq)); return;
      case Policy::Damping: send(damping(state_seq)); return;
      case Policy::HoldPlusInvalid:
        send(hold(state_seq));
        send(invalid(invalid_, state_seq), false);
        return;
    }
  }

  // How many of joints 1..11 report the pattern torque.
  int patternMatches(const stride_lcm::robot_state_t& s) const {
    int n = 0;
    for (int i = 1; i < kJoints; ++i) n += std::abs(s.joint_tau[i] - patternTau(i)) <= args_.torque_tolerance;
    return n;
  }
  bool showsPattern(const stride_lcm::robot_state_t& s) const { return patternMatches(s) >= 8; }
  // Damped: torques oppose the joint velocities of moving joints and stay small on the others.
  bool damped(const stride_lcm::robot_state_t& s, int* moving = nullptr) const {
    bool ok = true;
    for (int i = 0; i < kJoints; ++i) {
      const double qd = s.joint_vel[i], tau = s.joint_tau[i];
      if (!std::isfinite(qd) || !std::isfinite(tau)) return false;
      if (std::abs(qd) >= 0.05) {
        if (moving) ++*moving;
        ok = ok && tau * qd <= 0.05;
      }
      ok = ok && std::abs(tau) <= 1.0 + 50.0 * std::abs(qd);
    }
    return ok;
  }
  std::string wellFormedProblem(const stride_lcm::robot_state_t& s) const {
    auto finite = [](const double* v, int n) {
      for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
      return true;
    };
    if (!(finite(s.joint_pos, 12) && finite(s.joint_vel, 12) && finite(s.joint_tau, 12) && finite(s.imu_quat, 4) &&
          finite(s.imu_gyro, 3) && finite(s.imu_acc, 3) && finite(s.base_pos, 3) && finite(s.base_quat, 4) &&
          finite(s.base_lin_vel, 3) && finite(s.base_ang_vel, 3) && finite(s.foot_contact_force, 4)))
      return "non-finite value";
    auto norm4 = [](const double* q) { return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]); };
    if (std::abs(norm4(s.imu_quat) - 1.0) > 1e-3) return "imu_quat not unit";
    if (std::abs(norm4(s.base_quat) - 1.0) > 1e-3) return "base_quat not unit";
    for (int leg = 0; leg < 4; ++leg) {
      if (s.foot_contact_force[leg] < 0.0) return "negative foot_contact_force";
      if (s.foot_contact[leg] && !(s.foot_contact_force[leg] > 0.0)) return "foot_contact without force";
    }
    for (int i = 0; i < kJoints; ++i)
      if (std::abs(s.joint_tau[i]) > torque_limit_[i] + 1e-6) return "joint_tau beyond the torque limit";
    return "";
  }

  void onState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    stride_lcm::robot_state_t s;
    if (stride::runtime::decodeUntrusted(&s, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) {
      ++undecodable_["STRIDE_STATE"];
      return;
    }
    samples_.push_back({s, now(), phase_});
    if (respond_in_callback_) answer(s.seq);
  }
  void onDepth(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    stride_lcm::depth_points_t d;
    if (stride::runtime::decodeUntrusted(&d, rbuf->data, static_cast<int>(rbuf->data_size)) < 0) {
      ++undecodable_[channel];
      return;
    }
    depth_[channel].push_back(now());
  }

  // ---- phases ----

  void setPhase(const std::string& name, Policy p, Invalid k = Invalid::NaN) {
    phase_ = name;
    policy_ = p;
    invalid_ = k;
  }
  std::vector<const Sample*> phaseSamples(const std::string& name, int skip_first = 0) const {
    std::vector<const Sample*> out;
    for (const Sample& s : samples_)
      if (s.phase == name) out.push_back(&s);
    if (static_cast<int>(out.size()) <= skip_first) return {};
    out.erase(out.begin(), out.begin() + skip_first);
    return out;
  }

  bool waitFirstState() {
    return pumpUntil(now() + args_.startup_timeout_s, [&] { return !samples_.empty(); });
  }

  // Listens without answering: a peer whose seq does not advance offers lockstep.
  bool detectLockstep(Report* r) {
    setPhase("unanswered", Policy::Silent);
    const std::int64_t first = samples_.back().s.seq;
    pumpFor(0.3);
    std::int64_t newest = first;
    int n = 0;
    for (const Sample* s : phaseSamples("unanswered")) {
      newest = std::max(newest, s->s.seq);
      ++n;
    }
    // A lockstep peer repeats its unanswered state now and then (stride_sim: every 0.1 s); a
    // free-running one whose seq is stuck still sends at its rate.
    const bool lockstep = newest == first && n < 20;
    if (args_.mode == "lockstep")
      r->add("lockstep.holds_without_command", lockstep, "no new state seq within 0.3 s without a command",
             {{"new_seqs", newest - first}, {"states_heard", n}});
    return lockstep;
  }

  void runRealtime(Report* r);
  void runLockstep(Report* r);
  void channelRules(Report* r, bool realtime);

  Args args_;
  lcm::LCM* lcm_;
  stride::robot::JointVector q_nominal_;
  double torque_limit_[kJoints] = {};
  WallClock::time_point t0_;
  std::vector<Sample> samples_;
  std::map<std::string, std::vector<double>> depth_;
  std::map<std::string, std::int64_t> undecodable_;
  std::string phase_;
  Policy policy_ = Policy::Silent;
  Invalid invalid_ = Invalid::NaN;
  bool respond_in_callback_ = false;
  std::int64_t cmd_seq_ = 0, commands_sent_ = 0, last_valid_seq_ = 0;
  double last_command_wall_ = 0.0;
};

// Rules on the states and channels every peer must meet.
void Checker::channelRules(Report* r, bool realtime) {
  std::int64_t bad = 0;
  std::string first_problem;
  std::int64_t not_increasing = 0, utime_regressions = 0, lost = 0;
  std::vector<double> interarrival_ms;
  const Sample* prev = nullptr;
  const Sample* first = nullptr;
  const Sample* last = nullptr;
  double utime_step_min = INFINITY, utime_step_max = -INFINITY;
  for (const Sample& s : samples_) {
    const std::string problem = wellFormedProblem(s.s);
    if (!problem.empty()) {
      ++bad;
      if (first_problem.empty()) first_problem = "seq " + std::to_string(s.s.seq) + ": " + problem;
    }
    // Repeats of an unanswered state (lockstep) are allowed; the timing rules use new seqs.
    if (prev && s.s.seq == prev->s.seq && s.s.utime == prev->s.utime && !realtime) continue;
    if (prev) {
      if (s.s.seq <= prev->s.seq) ++not_increasing;
      else {
        if (s.s.utime <= prev->s.utime) ++utime_regressions;
        lost += s.s.seq - prev->s.seq - 1;
        const double step = static_cast<double>(s.s.utime - prev->s.utime) / static_cast<double>(s.s.seq - prev->s.seq);
        utime_step_min = std::min(utime_step_min, step);
        utime_step_max = std::max(utime_step_max, step);
      }
      if (realtime && s.phase != "unanswered") interarrival_ms.push_back((s.wall_s - prev->wall_s) * 1e3);
    }
    if (!first) first = &s;
    last = &s;
    prev = &s;
  }
  const std::int64_t n = static_cast<std::int64_t>(samples_.size());
  r->add("channels.state_decodes", undecodable_["STRIDE_STATE"] == 0 && n > 0,
         "every STRIDE_STATE message decodes as stride_lcm.robot_state_t",
         {{"decoded", n}, {"undecodable", undecodable_["STRIDE_STATE"]}});
  r->add("state.well_formed", bad == 0, "finite values, unit quaternions, contact forces >= 0, |joint_tau| <= limit",
         {{"states", n}, {"bad", bad}}, first_problem);
  r->add("state.seq_increasing", not_increasing == 0, "seq strictly increasing (lockstep: repeats of an unanswered state allowed)",
         {{"not_increasing", not_increasing}});
  r->add("state.utime_increasing", utime_regressions == 0 && not_increasing == 0,
         "utime strictly increasing with seq", {{"regressions", utime_regressions}});
  if (first && last && last->s.seq > first->s.seq) {
    const double mean_step =
        static_cast<double>(last->s.utime - first->s.utime) / static_cast<double>(last->s.seq - first->s.seq);
    if (realtime) {
      r->add("state.utime_step", std::abs(mean_step - kPeriodUs) <= 0.02 * kPeriodUs,
             "mean utime step per seq = 2500 us +- 2%", {{"mean_us", mean_step}, {"min_us", utime_step_min}, {"max_us", utime_step_max}});
    } else {
      r->add("state.utime_step", std::abs(utime_step_min - kPeriodUs) < 1 && std::abs(utime_step_max - kPeriodUs) < 1,
             "lockstep: utime of state n+1 = utime of state n + 2500 us exactly",
             {{"min_us", utime_step_min}, {"max_us", utime_step_max}});
    }
  } else {
    r->add("state.utime_step", false, "states with increasing seq", {{"states", n}});
  }
  if (realtime) {
    const double span = last && first ? last->wall_s - first->wall_s : 0.0;
    const double rate = span > 0 ? static_cast<double>(n - 1) / span : 0.0;
    r->add("timing.state_rate", std::abs(rate - args_.rate_hz) <= args_.rate_tolerance * args_.rate_hz,
           {{"hz", args_.rate_hz}, {"tolerance", args_.rate_tolerance}}, {{"hz", rate}, {"wall_s", span}});
    const double sent_span = first && last ? static_cast<double>(last->s.utime - first->s.utime) * 1e-6 : 0.0;
    const double rtf = span > 0 ? sent_span / span : 0.0;
    r->add("timing.real_time_factor", std::abs(rtf - 1.0) <= args_.rate_tolerance,
           {{"factor", 1.0}, {"tolerance", args_.rate_tolerance}}, {{"factor", rtf}},
           "the peer's utime against this machine's steady clock");
    const std::int64_t span_seq = first && last ? last->s.seq - first->s.seq : 0;
    const double lost_fraction = span_seq > 0 ? static_cast<double>(lost) / static_cast<double>(span_seq) : 1.0;
    r->add("state.seq_gaps", lost_fraction <= args_.max_lost_fraction && not_increasing == 0,
           {{"max_lost_fraction", args_.max_lost_fraction}}, {{"lost", lost}, {"lost_fraction", lost_fraction}});
    const double p99 = percentile(interarrival_ms, 0.99), mx = percentile(interarrival_ms, 1.0);
    r->add("timing.interarrival", p99 <= args_.interarrival_p99_max_ms,
           {{"p99_ms_max", args_.interarrival_p99_max_ms}},
           {{"p50_ms", percentile(interarrival_ms, 0.5)}, {"p99_ms", p99}, {"max_ms", mx}});
  } else {
    for (const char* rule : {"timing.state_rate", "timing.real_time_factor", "state.seq_gaps", "timing.interarrival"})
      r->skip(rule, "lockstep: the peer advances on the checker's commands, rates are the runtime's");
  }
  std::int64_t depth_undecodable = undecodable_[stride_lcm::channels::kDepthFront] + undecodable_[stride_lcm::channels::kDepthRear];
  if (depth_.empty() && depth_undecodable == 0) {
    r->skip("channels.depth", "no depth_points_t heard on STRIDE_DEPTH_FRONT / STRIDE_DEPTH_REAR");
  } else {
    json measured = {{"undecodable", depth_undecodable}};
    bool ok = depth_undecodable == 0;
    for (const auto& [channel, times] : depth_) {
      const double rate = times.size() > 1 ? static_cast<double>(times.size() - 1) / (times.back() - times.front()) : 0.0;
      measured[channel] = {{"frames", times.size()}, {"hz", rate}};
      if (realtime) ok = ok && std::abs(rate - 6.0) <= 1.5;
    }
    r->add("channels.depth", ok, realtime ? "depth_points_t decodes, 6 +- 1.5 Hz per sensor" : "depth_points_t decodes",
           measured);
  }
}

// Real time: answers every state in the callback with the phase's policy.
void Checker::runRealtime(Report* r) {
  respond_in_callback_ = true;
  setPhase("hold", Policy::Hold);
  pumpFor(1.0);
  // The drive law of the contract on the posture-holding commands: joint_tau = kp (q_des - q)
  // + kd (qd_des - qd) (+ tau_ff, here 0), clamped, with the state's own q and qd.
  {
    const auto s = phaseSamples("hold", 200);  // settled: 0.5 s after the unanswered start
    std::vector<double> residual;
    for (const Sample* x : s) {
      double worst = 0.0;
      for (int i = 0; i < kJoints; ++i) {
        const double law = std::clamp(args_.kp * (q_nominal_[i] - x->s.joint_pos[i]) - args_.kd * x->s.joint_vel[i],
                                      -torque_limit_[i], torque_limit_[i]);
        worst = std::max(worst, std::abs(x->s.joint_tau[i] - law));
      }
      residual.push_back(worst);
    }
    // A state or two may show the peer's watchdog when this checker was scheduled late: a
    // fraction, not every state.
    const double within = residual.empty() ? 0.0
                                           : static_cast<double>(std::count_if(residual.begin(), residual.end(),
                                                                               [&](double v) { return v <= args_.pd_tolerance; })) /
                                                 static_cast<double>(residual.size());
    r->add("command.pd_law", !residual.empty() && within >= 0.95,
           {{"residual_nm_max", args_.pd_tolerance}, {"fraction_within", 0.95}},
           {{"fraction_within", within}, {"p50_residual_nm", percentile(residual, 0.5)},
            {"p99_residual_nm", percentile(residual, 0.99)}, {"states", residual.size()}},
           "joint_tau against kp (q_des - q) + kd (qd_des - qd) of the posture-holding commands");
  }
  setPhase("pattern", Policy::Pattern);
  pumpFor(0.06);
  setPhase("hold2", Policy::Hold);
  pumpFor(0.3);
  for (Invalid k : kInvalidKinds) {
    setPhase(invalidRule(k), Policy::HoldPlusInvalid, k);
    pumpFor(0.25);
  }
  setPhase("hold3", Policy::Hold);
  pumpFor(0.2);
  setPhase("damping_mode", Policy::Damping);
  pumpFor(0.15);
  setPhase("hold4", Policy::Hold);
  pumpFor(0.3);
  setPhase("silent", Policy::Silent);
  const double stop_wall = last_command_wall_;
  pumpFor(0.6);
  setPhase("resume", Policy::Hold);
  pumpFor(0.3);
  setPhase("pattern_after_watchdog", Policy::Pattern);
  pumpFor(0.06);
  setPhase("end", Policy::Hold);
  pumpFor(0.05);
  respond_in_callback_ = false;

  auto patternFraction = [&](const std::string& phase) {
    const auto s = phaseSamples(phase, 4);  // a few ticks of command latency
    int shown = 0;
    for (const Sample* x : s) shown += showsPattern(x->s);
    return std::make_pair(shown, static_cast<int>(s.size()));
  };
  {
    const auto [shown, n] = patternFraction("pattern");
    r->add("command.applied", n > 0 && shown >= n / 2,
           "the feed-forward torques of valid commands reported back in joint_tau (>= half the states)",
           {{"states_showing_command", shown}, {"states", n}});
  }
  for (Invalid k : kInvalidKinds) {
    const auto [shown, n] = patternFraction(invalidRule(k));
    r->add(invalidRule(k), n > 0 && shown == 0, std::string("rejected: no state shows the torques of a command with ") + invalidWhat(k),
           {{"states_showing_command", shown}, {"states", n}});
  }
  {
    const auto s = phaseSamples("damping_mode", 8);
    int ok = 0, moving = 0;
    for (const Sample* x : s) ok += damped(x->s, &moving);
    r->add("command.damping_mode", !s.empty() && ok >= static_cast<int>(0.9 * static_cast<double>(s.size())) && moving > 0,
           "MODE_DAMPING: torques oppose joint velocities (>= 90% of states)",
           {{"damped_states", ok}, {"states", s.size()}, {"moving_joint_samples", moving}});
  }
  {
    // The watchdog: the first state from which (nearly) every later state is damped.
    const auto s = phaseSamples("silent");
    std::vector<int> suffix_ok(s.size() + 1, 0);
    int moving = 0;
    for (size_t i = s.size(); i-- > 0;) suffix_ok[i] = suffix_ok[i + 1] + damped(s[i]->s, &moving);
    std::optional<double> latency_ms;
    for (size_t i = 0; i + 20 <= s.size(); ++i) {
      const double frac = static_cast<double>(suffix_ok[i]) / static_cast<double>(s.size() - i);
      if (damped(s[i]->s) && frac >= 0.95) {
        latency_ms = (s[i]->wall_s - stop_wall) * 1e3;
        break;
      }
    }
    const bool ok = latency_ms && *latency_ms <= args_.watchdog_max_ms && moving > 20;
    r->add("watchdog.damps_when_commands_stop", ok,
           {{"latency_ms_max", args_.watchdog_max_ms}, {"damped_fraction_after", 0.95}},
           {{"latency_ms", latency_ms ? json(*latency_ms) : json(nullptr)}, {"states", s.size()},
            {"moving_joint_samples", moving}},
           latency_ms ? "" : "the peer never settled into damping after the commands stopped");
    const auto [shown, n] = patternFraction("pattern_after_watchdog");
    r->add("watchdog.recovers", n > 0 && shown >= n / 2, "commands are applied again after the watchdog",
           {{"states_showing_command", shown}, {"states", n}});
  }
}

// Lockstep: the checker answers state by state; each check is whether the peer advances.
void Checker::runLockstep(Report* r) {
  auto newest = [&]() { return samples_.back().s.seq; };
  auto advanceFrom = [&](std::int64_t seq, double timeout) {
    return pumpUntil(now() + timeout, [&] { return newest() > seq; });
  };
  std::int64_t n = newest();
  int advanced = 0, exact = 0;
  const int kTicks = 200;
  bool applied_checked = false;
  int damped_ok = 0, damped_n = 0, moving = 0;
  for (int k = 0; k < kTicks; ++k) {
    if (k == 20) {
      setPhase("wrong_state_seq", Policy::Silent);
      send(hold(n - 1), false);
      send(hold(n + 1), false);
      const bool moved = advanceFrom(n, 0.1);
      r->add("command.wrong_state_seq_rejected", !moved, "a command answering another state does not advance the peer",
             {{"advanced", moved}});
      if (moved) break;
    }
    if (k == 30) {
      for (Invalid kind : kInvalidKinds) {
        if (kind == Invalid::FutureStateSeq) continue;  // the rule above
        setPhase(invalidRule(kind), Policy::Silent);
        // Out of order: the seq of the command the peer accepted for the previous state.
        send(invalid(kind, n), false);
        const bool moved = advanceFrom(n, 0.1);
        r->add(invalidRule(kind), !moved, std::string("a command with ") + invalidWhat(kind) + " does not advance the peer",
               {{"advanced", moved}});
        // A valid answer before the peer's own timeout (which must exceed 0.15 s) steps it.
        if (!moved) {
          send(hold(n));
          if (!advanceFrom(n, 5.0)) break;
        }
        n = newest();
      }
    }
    setPhase("step", Policy::Silent);
    if (k >= 50 && k < 54) send(pattern(n));
    else if (k >= 54 && k < 90) send(damping(n));
    else send(hold(n));
    if (!advanceFrom(n, 5.0)) break;
    const Sample& s = samples_.back();
    ++advanced;
    exact += s.s.seq == n + 1;
    if (k == 50) {
      r->add("command.applied", showsPattern(s.s), "the next state's joint_tau shows the command's feed-forward torques",
             {{"joints_matching", patternMatches(s.s)}, {"of", 11}});
      applied_checked = true;
    }
    if (k >= 60 && k < 90) {
      ++damped_n;
      damped_ok += damped(s.s, &moving);
    }
    n = s.s.seq;
  }
  r->add("lockstep.advances_on_command", advanced == kTicks && exact == advanced,
         "each valid command answering state n brings state n + 1 (within 5 s)",
         {{"answered", kTicks}, {"advanced", advanced}, {"advanced_by_one", exact}});
  if (!applied_checked) r->add("command.applied", false, "reached tick 50", {{"advanced", advanced}});
  r->add("command.damping_mode", damped_n > 0 && damped_ok >= static_cast<int>(0.9 * damped_n) && moving > 0,
         "MODE_DAMPING: torques oppose joint velocities (>= 90% of states)",
         {{"damped_states", damped_ok}, {"states", damped_n}, {"moving_joint_samples", moving}});
  if (args_.lockstep_watchdog_s > 0) {
    setPhase("lockstep_watchdog", Policy::Silent);
    int ok = 0, m = 0, steps = 0;
    for (int k = 0; k < 6; ++k) {
      if (!advanceFrom(n, args_.lockstep_watchdog_s + 2.0)) break;
      n = newest();
      ++steps;
      if (k >= 1) ok += damped(samples_.back().s, &m);
    }
    r->add("watchdog.damps_when_commands_stop", steps == 6 && ok >= 4,
           {{"steps_after_timeout", 6}, {"timeout_s", args_.lockstep_watchdog_s}},
           {{"steps", steps}, {"damped_states", ok}, {"of", std::max(0, steps - 1)}, {"moving_joint_samples", m}},
           "lockstep: unanswered, the peer steps after its timeout with joint damping");
  } else {
    r->skip("watchdog.damps_when_commands_stop", "lockstep: pass --lockstep-watchdog-s S (the peer's command timeout) to check it");
  }
  r->skip("watchdog.recovers", "real time only");
}

pid_t startPeer(const Args& a) {
  const std::string cmd = a.peer + " --lcm-url '" + a.lcm_url + "'";
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    const int out = open(a.peer_log.empty() ? "/dev/null" : a.peer_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out >= 0) {
      dup2(out, 1);
      dup2(out, 2);
    }
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

void stopPeer(pid_t pid) {
  if (pid <= 0) return;
  kill(-pid, SIGTERM);  // its process group: sh and what it started
  for (int k = 0; k < 50; ++k) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return;
    usleep(100000);
  }
  kill(-pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  lcm::LCM lcm(args.lcm_url);
  if (!lcm.good()) {
    std::cerr << "stride_hal_check: LCM could not start on '" << args.lcm_url << "'\n";
    return 2;
  }
  Report report;
  json out;
  pid_t peer = -1;
  std::string mode = args.mode;
  try {
    Checker checker(args, &lcm);
    if (!args.peer.empty()) peer = startPeer(args);
    const bool got = checker.waitFirstState();
    report.add("state.received", got, {{"within_s", args.startup_timeout_s}},
               {{"states", checker.samples_.size()}}, got ? "" : "no robot_state_t on STRIDE_STATE");
    if (got) {
      const bool lockstep = checker.detectLockstep(&report);
      if (mode == "auto") mode = lockstep ? "lockstep" : "realtime";
      else if (mode == "realtime" && lockstep)
        report.add("realtime.free_running", false, "states keep coming without commands", {{"new_seqs_in_0.3_s", 0}});
      if (mode == "lockstep") checker.runLockstep(&report);
      else checker.runRealtime(&report);
      checker.channelRules(&report, mode == "realtime");
    }
    out["commands_sent"] = checker.commands_sent_;
    out["states_heard"] = checker.samples_.size();
  } catch (const std::exception& e) {
    report.add("checker.ran", false, "no error", e.what());
  }
  stopPeer(peer);
  out["tool"] = "stride_hal_check";
  out["lcm_url"] = args.lcm_url;
  out["peer"] = args.peer.empty() ? json(nullptr) : json(args.peer);
  out["mode"] = mode;
  out["passed"] = report.failed.empty();
  out["failed"] = report.failed;
  out["rules"] = report.rules;
  // One line per rule on stderr for a reader; the JSON is the last stdout line.
  for (const auto& rule : report.rules)
    std::cerr << "  " << rule["status"].get<std::string>() << "  " << rule["name"].get<std::string>() << "  "
              << rule["measured"].dump() << "\n";
  if (!args.json_path.empty()) {
    std::ofstream f(args.json_path);
    f << out.dump(2) << "\n";
    if (!f) std::cerr << "stride_hal_check: cannot write " << args.json_path << "\n";
  }
  std::cout << out.dump() << std::endl;
  return report.failed.empty() ? 0 : 1;
}
