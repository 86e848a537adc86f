// The WBC loop's logic against a scripted HAL (frames from a list, commands recorded): one
// command per state answering its seq in lockstep, the sim-time clock, joins, the fault stop;
// in real time: damping when frames stop (watchdog), stale ticks counted, the end of the stream.
#include <stride/runtime/wbc_loop.hpp>

#include <stride/wbc/controller_model.hpp>

#include <gtest/gtest.h>

#include <deque>
#include <mutex>
#include <thread>

using namespace stride;
using namespace stride::runtime;

namespace {

const robot::RobotDescription& desc() {
  static const auto d = robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  return d;
}

// Standing frames: nominal joints, base at the nominal height, all feet in contact.
SensorFrame standingFrame(std::int64_t seq) {
  SensorFrame f;
  f.seq = seq;
  f.utime = seq * 2500;
  for (int j = 0; j < 12; ++j) f.joint_pos[static_cast<size_t>(j)] = desc().nominalJoints()[j];
  f.base_pos = {0.0, 0.0, desc().srbd().nominal_base_height};
  f.foot_contact = {true, true, true, true};
  return f;
}

// Lockstep: hands out the next frame only after the previous one was answered (like the sim).
class ScriptedHal final : public Hal {
 public:
  ScriptedHal(int frames, const RuntimeClock* clock, bool lockstep) : frames_(frames), clock_(clock), lockstep_(lockstep) {}
  ReadStatus read(SensorFrame* frame, Nanos timeout) override {
    const bool answered = next_ == 0 || (!commands.empty() && commands.back().state_seq == next_ - 1);
    if (next_ < frames_ && (!lockstep_ || answered)) {
      if (!lockstep_ && stall_from_ >= 0 && next_ >= stall_from_ && next_ < stall_to_) {
        ++next_;  // frames lost while the peer stalls
        std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<Nanos>(timeout, 2500000)));
        return ReadStatus::Timeout;
      }
      *frame = standingFrame(next_++);
      frame->received = clock_->now();
      ++counters_.accepted;
      if (!lockstep_) std::this_thread::sleep_for(std::chrono::microseconds(100));
      return ReadStatus::Fresh;
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<Nanos>(timeout, 5000000)));
    return ReadStatus::Timeout;
  }
  bool write(const CommandFrame& c) override {
    commands.push_back(c);
    ++counters_.commands_sent;
    return true;
  }
  const HalCounters& counters() const override { return counters_; }
  void stallBetween(int from, int to) {
    stall_from_ = from;
    stall_to_ = to;
  }
  std::vector<CommandFrame> commands;

 private:
  int frames_;
  const RuntimeClock* clock_;
  bool lockstep_;
  int next_ = 0;
  int stall_from_ = -1, stall_to_ = -1;
  HalCounters counters_;
};

struct Rig {
  explicit Rig(bool lockstep)
      : wbc(desc(), wbc::ControllerModel::build(desc()), wbc::WbcGains{}, 0.0025), reference(desc(), wbc::StandMotion{}) {
    if (lockstep) clock = std::make_unique<LockstepClock>();
    else clock = std::make_unique<SteadyClock>();
  }
  std::unique_ptr<RuntimeClock> clock;
  wbc::WholeBodyController wbc;
  StandReferenceSource reference;
};

}  // namespace

TEST(WbcLoop, LockstepAnswersEveryStateOnSimTime) {
  Rig rig(true);
  ScriptedHal hal(401, rig.clock.get(), true);
  WbcLoopOptions o;
  o.duration_s = 1.0;
  o.stream_end_timeout = 100000000;
  o.stop_commands_after_s = 0.5;
  WbcLoop loop(o, &hal, rig.clock.get(), &rig.wbc, &rig.reference);
  std::vector<Nanos> tick_times;
  loop.on_tick = [&](Nanos t) { tick_times.push_back(t); };
  loop.run();
  const WbcLoopStats& st = loop.stats();
  // Commands answer states 0 .. 199 (t < 0.5 s); after the stop no command, so the scripted
  // peer (like the lockstep sim) gives no further state.
  ASSERT_EQ(hal.commands.size(), 200u);
  for (size_t k = 0; k < hal.commands.size(); ++k) {
    EXPECT_EQ(hal.commands[k].state_seq, static_cast<std::int64_t>(k));
    EXPECT_EQ(hal.commands[k].mode, CommandFrame::Mode::TorquePd);
  }
  EXPECT_EQ(st.ticks, 201);
  EXPECT_EQ(tick_times[100], 250000000);  // the runtime clock is the state's utime
  EXPECT_EQ(rig.clock->now(), 500000000);
  EXPECT_EQ(st.failed_solves, 0);
  // Standing still on the reference: tiny torques beyond gravity compensation, finite.
  for (double tau : hal.commands.back().tau_ff) EXPECT_LT(std::abs(tau), 80.0);
}

TEST(WbcLoop, RealTimeDampsWhenFramesStopAndEndsWithTheStream) {
  Rig rig(false);
  ScriptedHal hal(600, rig.clock.get(), false);
  hal.stallBetween(200, 240);  // about 0.1 s without frames
  WbcLoopOptions o;
  o.duration_s = 0;  // until the stream ends
  o.stream_end_timeout = 200000000;
  o.watchdog = 10000000;
  o.fresh_wait = 0;
  WbcLoop loop(o, &hal, rig.clock.get(), &rig.wbc, &rig.reference);
  loop.run();
  const WbcLoopStats& st = loop.stats();
  EXPECT_GE(st.watchdog_trips, 1);
  EXPECT_GT(st.damping_commands, 0);
  EXPECT_GT(st.stale_ticks, 0);
  bool saw_damping = false, torque_after = false;
  for (const auto& c : hal.commands) {
    if (c.mode == CommandFrame::Mode::Damping) {
      saw_damping = true;
      EXPECT_DOUBLE_EQ(c.kd[0], o.damping_kd);
      EXPECT_DOUBLE_EQ(c.tau_ff[0], 0.0);
    } else if (saw_damping) {
      torque_after = true;  // torque control resumes with fresh frames
    }
  }
  EXPECT_TRUE(saw_damping);
  EXPECT_TRUE(torque_after);
}
