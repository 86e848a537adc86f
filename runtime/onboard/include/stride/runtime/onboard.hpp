#pragma once
// The onboard runtime as one object: HAL (LCM), runtime clock, the WBC loop on its own thread,
// periodic tasks (telemetry; MPC and perception join here), and the run summary.
//
// Thread structure (priorities in real time, SCHED_FIFO where permitted):
//   wbc         400 Hz, released by each state (lockstep) or 2.5 ms deadlines     prio 80
//   mpc         f Hz PeriodicTask on the runtime clock                             prio 60
//   perception  6 Hz PeriodicTask on the runtime clock                             prio 40
//   telemetry   1 Hz PeriodicTask: timing_stats_t / timing_samples_t on LCM        default

#include <stride/runtime/clock.hpp>
#include <stride/runtime/wbc_loop.hpp>
#include <stride/scenario/scenario.hpp>
#include <stride/wbc/types.hpp>

#include <functional>
#include <memory>
#include <string>

namespace stride::runtime {

class TimingPublisher;
struct OnboardConfig;

// Locomotion beyond standing (walk, trot: the MPC and its threads) plugs in here. The executable
// builds it (runtime/mpc's WalkingStack), so the onboard core does not depend on the planner.
class OnboardExtension {
 public:
  virtual ~OnboardExtension() = default;
  virtual ReferenceSource* reference() = 0;       // replaces the stand reference for the WBC
  virtual void addTiming(TimingPublisher* publisher) = 0;
  virtual void start() = 0;                       // after the telemetry task, before the WBC thread
  virtual void stop() = 0;                        // after the WBC thread ended (unblocks and joins)
  virtual std::string summaryJson() const = 0;    // a JSON object merged into the run summary
};
using OnboardExtensionFactory =
    std::function<std::unique_ptr<OnboardExtension>(const OnboardConfig&, const robot::RobotDescription&, RuntimeClock*)>;

struct OnboardConfig {
  std::string scenario_path;
  scenario::Scenario scenario;
  bool lockstep = true;
  std::string lcm_url;
  double duration_s = 0.0;          // 0: the scenario's; < 0: until the state stream ends
  double stand_up_s = 1.0;
  double settle_extra_s = 1.0;      // errors count from stand-up end + this
  WbcLoopOptions loop;
  wbc::WbcGains gains;
  double telemetry_period_s = 1.0;
  bool lock_memory = true;          // mlockall(MCL_CURRENT | MCL_FUTURE) where permitted
  // Real time with a WBC CPU: every other thread of the process (MPC, perception, LCM receive
  // threads, telemetry) is kept off that CPU, so the 400 Hz loop shares it with nothing of ours.
  bool exclusive_wbc_cpu = true;
  OnboardExtensionFactory extension;  // empty: stand / scripted base motion
};

// Runs until the duration or the end of the state stream; returns the summary as one JSON line.
std::string runOnboard(const OnboardConfig& config);

}  // namespace stride::runtime
