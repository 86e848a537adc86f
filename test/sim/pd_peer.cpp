// stride_sim_pd_peer: the smallest HAL peer for stride_sim. It answers every robot_state_t with
// a joint_command_t holding the nominal stance by joint PD (state_seq = the state's seq), so the
// simulator's lockstep, watchdog and validation can be tested without the runtime.
//   --lcm-url URL         the simulator's URL
//   --kp KP --kd KD       PD gains (default 300, 8)
//   --stop-at-seq N       stop answering from state seq N on (watchdog tests)
//   --bad-at-seq N        before answering state N send one command of each invalid kind
//   --exit-after-s S      wall-time limit (default 60)
// On exit (SIGTERM or the limit) it prints {"states", "answered", "depth_front", "depth_rear",
// "depth_points_valid"}: what it received.
#include <stride/robot/robot_description.hpp>
#include <stride_lcm/channels.hpp>
#include <stride_lcm/depth_points_t.hpp>
#include <stride_lcm/joint_command_t.hpp>
#include <stride_lcm/robot_state_t.hpp>

#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

struct Peer {
  lcm::LCM* lcm = nullptr;
  stride::robot::JointVector q_nominal;
  double kp = 300, kd = 8;
  long long stop_at = -1, bad_at = -1;
  std::int64_t seq = 0;
  long long answered = 0, states = 0, depth_front = 0, depth_rear = 0, depth_points_valid = 0;

  void onDepth(const lcm::ReceiveBuffer*, const std::string& channel, const stride_lcm::depth_points_t* d) {
    ++(channel == stride_lcm::channels::kDepthFront ? depth_front : depth_rear);
    for (const auto& p : d->points) depth_points_valid += std::isfinite(p[0]) ? 1 : 0;
  }

  stride_lcm::joint_command_t hold(std::int64_t state_seq) {
    stride_lcm::joint_command_t c{};
    c.utime = state_seq * 2500;
    c.seq = ++seq;
    c.state_seq = state_seq;
    c.mode = stride_lcm::joint_command_t::MODE_TORQUE_PD;
    for (int i = 0; i < stride::robot::kNumJoints; ++i) {
      c.tau_ff[i] = 0;
      c.q_des[i] = q_nominal[i];
      c.qd_des[i] = 0;
      c.kp[i] = kp;
      c.kd[i] = kd;
    }
    return c;
  }

  void onState(const lcm::ReceiveBuffer*, const std::string&, const stride_lcm::robot_state_t* s) {
    ++states;
    if (stop_at >= 0 && s->seq >= stop_at) return;
    if (s->seq == bad_at) {
      auto nan = hold(s->seq);
      nan.q_des[3] = std::nan("");
      lcm->publish(stride_lcm::channels::kCommand, &nan);
      auto stale = hold(s->seq - 1);
      lcm->publish(stride_lcm::channels::kCommand, &stale);
      auto mode = hold(s->seq);
      mode.mode = 7;
      lcm->publish(stride_lcm::channels::kCommand, &mode);
      auto gain = hold(s->seq);
      gain.kd[0] = -1;
      lcm->publish(stride_lcm::channels::kCommand, &gain);
      auto good = hold(s->seq);
      auto old = good;
      old.seq = 1;  // below the last accepted seq
      lcm->publish(stride_lcm::channels::kCommand, &old);
      lcm->publish(stride_lcm::channels::kCommand, &good);
      ++answered;
      return;
    }
    auto c = hold(s->seq);
    lcm->publish(stride_lcm::channels::kCommand, &c);
    ++answered;
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  Peer peer;
  double exit_after = 60;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::cerr << "stride_sim_pd_peer: " << a << " needs a value\n";
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--lcm-url") url = v;
    else if (a == "--kp") peer.kp = std::stod(v);
    else if (a == "--kd") peer.kd = std::stod(v);
    else if (a == "--stop-at-seq") peer.stop_at = std::stoll(v);
    else if (a == "--bad-at-seq") peer.bad_at = std::stoll(v);
    else if (a == "--exit-after-s") exit_after = std::stod(v);
    else {
      std::cerr << "stride_sim_pd_peer: unknown option " << a << "\n";
      return 2;
    }
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  const auto description =
      stride::robot::RobotDescription::fromUrdfFile(stride::robot::RobotDescription::defaultUrdfPath());
  peer.q_nominal = description.nominalJoints();
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::cerr << "stride_sim_pd_peer: LCM failed on " << url << "\n";
    return 1;
  }
  peer.lcm = &lcm;
  lcm.subscribe(stride_lcm::channels::kState, &Peer::onState, &peer);
  lcm.subscribe(stride_lcm::channels::kDepthFront, &Peer::onDepth, &peer);
  lcm.subscribe(stride_lcm::channels::kDepthRear, &Peer::onDepth, &peer);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < exit_after)
    lcm.handleTimeout(20);
  std::cout << "{\"states\":" << peer.states << ",\"answered\":" << peer.answered
            << ",\"depth_front\":" << peer.depth_front << ",\"depth_rear\":" << peer.depth_rear
            << ",\"depth_points_valid\":" << peer.depth_points_valid << "}" << std::endl;
  return 0;
}
