#include "stride/runtime/onboard.hpp"

#include <stride/runtime/lcm_hal.hpp>
#include <stride/runtime/periodic_task.hpp>
#include <stride/runtime/telemetry.hpp>
#include <stride/wbc/controller_model.hpp>
#include <stride/wbc/whole_body_controller.hpp>

#include <nlohmann/json.hpp>

#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <memory>
#include <optional>
#include <set>
#include <thread>

namespace stride::runtime {
namespace {

template <typename T>
nlohmann::json percentiles(const std::vector<T>& v) {
  const Summary3 s = summarize(v);
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}};
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// Removes `cpu` from the calling thread's affinity mask (true: it is not in the mask now); false,
// mask unchanged, if that would leave no CPU or the mask cannot be changed.
bool keepOffCpu(int cpu) {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return false;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return false;
  if (!CPU_ISSET(cpu, &set)) return true;  // already off it (e.g. started inside a CPU shield)
  CPU_CLR(cpu, &set);
  if (CPU_COUNT(&set) == 0) return false;
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    std::fprintf(stderr, "stride_onboard: could not keep the other threads off cpu %d (%s); the WBC shares it\n", cpu,
                 std::strerror(errno));
    return false;
  }
  return true;
}

}  // namespace

std::string runOnboard(const OnboardConfig& config) {
  // Locked before any thread starts, so their stacks and every later allocation stay resident.
  std::atomic<bool> memory_locked{false};
  int mlock_error = 0;
  if (config.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      memory_locked.store(true);
    } else {
      mlock_error = errno;
      std::fprintf(stderr,
                   "stride_onboard: mlockall not permitted (%s); memory may be paged out, timing telemetry "
                   "memory_locked=false (needs CAP_IPC_LOCK or a memlock limit)\n",
                   std::strerror(mlock_error));
    }
  }
  // Before any thread starts: the threads created from here on (LCM's receive threads included)
  // inherit a mask without the WBC's CPU; the WBC thread alone pins itself there.
  const bool wbc_cpu_exclusive = !config.lockstep && config.exclusive_wbc_cpu && keepOffCpu(config.loop.cpu);
  const auto description =
      robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath());
  std::unique_ptr<RuntimeClock> clock;
  if (config.lockstep) clock = std::make_unique<LockstepClock>();
  else clock = std::make_unique<SteadyClock>();

  FrameCheckOptions checks;
  // Lockstep: seq n + 1 after n, unless the scenario drops states on purpose (then gaps are normal).
  checks.strict_sequence = config.lockstep && config.scenario.faults.state_drop == 0.0;
  // Real time: LCM's receive thread for the state stream one step below the WBC.
  std::optional<LcmHal> hal_storage;
  {
    ScopedRealtimePriority rx(config.lockstep ? 0 : config.loop.rt_priority - 1);
    hal_storage.emplace(config.lcm_url, checks, clock.get());
  }
  LcmHal& hal = *hal_storage;

  wbc::WholeBodyController controller(description, wbc::ControllerModel::build(description), config.gains,
                                      toSeconds(config.loop.period));
  wbc::StandMotion motion;
  motion.stand_up_duration_s = config.stand_up_s;
  const scenario::BaseMotion& bm = config.scenario.base_motion;
  if (bm.type == scenario::BaseMotion::Type::Sway) {
    motion.sway.lateral_amplitude_m = bm.lateral_m;
    motion.sway.yaw_amplitude_rad = bm.yaw_deg * M_PI / 180.0;
    motion.sway.pitch_amplitude_rad = bm.pitch_deg * M_PI / 180.0;
    motion.sway.height_amplitude_m = bm.height_m;
    motion.sway.frequency_hz = bm.freq_hz;
    // Not before the stand-up has finished.
    motion.sway.start_time_s = std::max(bm.start_s, config.stand_up_s);
    motion.sway.duration_s = bm.duration_s;
  }
  StandReferenceSource reference(description, motion);

  WbcLoopOptions loop = config.loop;
  // > 0: that long; 0: the scenario's duration; < 0: until the state stream ends.
  loop.duration_s = config.duration_s > 0 ? config.duration_s : (config.duration_s < 0 ? 0.0 : config.scenario.duration_s);
  loop.settle_s = config.stand_up_s + config.settle_extra_s;
  std::unique_ptr<OnboardExtension> extension;
  if (config.extension) extension = config.extension(config, description, clock.get());
  WbcLoop wbc_loop(loop, &hal, clock.get(), &controller, extension ? extension->reference() : &reference);

  TimingPublisher publisher(config.lcm_url, clock.get());
  std::int64_t wbc_overruns = 0;
  publisher.setMemoryLocked(&memory_locked);
  ThreadTimingInfo wbc_info{&wbc_loop.timing(), false, false, loop.cpu, &wbc_overruns};
  wbc_info.rt_priority_live = wbc_loop.rtPriorityFlag();
  publisher.add(wbc_info);
  if (extension) extension->addTiming(&publisher);
  TaskOptions telemetry_options;
  telemetry_options.name = "telemetry";
  telemetry_options.period = fromSeconds(config.telemetry_period_s);
  telemetry_options.first_release = telemetry_options.period;
  // Real time with a WBC CPU: which of our other threads may run there too (sampled once a window,
  // so threads started late, e.g. by OpenCV, are seen); the summary lists them.
  std::set<std::string> sharing_wbc_cpu;
  PeriodicTask telemetry(telemetry_options, clock.get(), [&](Nanos) {
    publisher.publishWindow();
    if (config.lockstep || config.loop.cpu < 0) return;
    for (const std::string& name : threadsAllowedOnCpu(config.loop.cpu))
      if (name != "stride-wbc") sharing_wbc_cpu.insert(name);
  });
  telemetry.start();

  if (extension) extension->start();
  std::thread wbc_thread([&] { wbc_loop.run(); });
  wbc_thread.join();
  clock->stop();
  if (extension) extension->stop();
  telemetry.stopAndJoin();
  const WbcLoopStats& st = wbc_loop.stats();
  wbc_overruns = st.overruns_skipped;
  publisher.publishWindow();

  nlohmann::json j;
  j["mode"] = config.lockstep ? "lockstep" : "realtime";
  j["scenario"] = config.scenario.name;
  j["ticks"] = st.ticks;
  j["first_time_s"] = st.first_time_s;
  j["last_time_s"] = st.last_time_s;
  j["commands"] = st.commands;
  j["damping_commands"] = st.damping_commands;
  j["wbc_ms"] = percentiles(st.exec_ms);
  j["wbc_qp_iterations"] = percentiles(st.qp_iterations);
  j["deadline_misses"] = st.deadline_misses;
  j["overruns_skipped"] = st.overruns_skipped;
  j["stale_ticks"] = st.stale_ticks;
  j["watchdog_trips"] = st.watchdog_trips;
  j["failed_solves"] = st.failed_solves;
  j["knee_guard_ticks"] = st.knee_guard_ticks;
  j["joint_target_clamps"] = st.joint_target_clamps;
  j["fallbacks"] = st.fallbacks;
  j["regain_events"] = st.regain_events;
  const char* const kCompensation[] = {"off", "auto", "fixed"};  // WbcLoopOptions::DelayCompensation order
  const double tick_ms = 1e3 * toSeconds(loop.period);
  j["actuation_delay"] = {{"compensation", kCompensation[static_cast<int>(loop.delay_compensation)]},
                          {"estimator_lag_ticks", st.estimator_lag_ticks},
                          {"baseline_lag_ticks", loop.baseline_lag_ticks},
                          {"compensated_ms_last", tick_ms * st.actuation_delay_ticks},
                          {"compensated_ms_max", tick_ms * st.max_actuation_delay_ticks},
                          {"compensated_ticks", st.delay_compensated_ticks}};
  const HalCounters& hc = hal.counters();
  nlohmann::json rej = nlohmann::json::object();
  for (int r = 0; r < kNumRejectReasons; ++r) rej[rejectReasonName(static_cast<RejectReason>(r))] = hc.rejected[static_cast<size_t>(r)];
  j["states_accepted"] = hc.accepted;
  j["states_rejected"] = hc.rejectedTotal();
  j["states_rejected_by_reason"] = rej;
  j["seq_gaps"] = hc.seq_gaps;
  j["commands_sent"] = hc.commands_sent;
  const double n = static_cast<double>(std::max<std::int64_t>(1, st.tracked_samples));
  j["tracked_from_s"] = loop.settle_s;
  j["tracked_samples"] = st.tracked_samples;
  j["base_pos_rmse_m"] = std::sqrt(st.pos_sq_sum / n);
  j["base_rot_rmse_deg"] = std::sqrt(st.rot_sq_sum / n);
  j["base_pos_max_err_m"] = st.pos_err_max;
  j["base_rot_max_err_deg"] = st.rot_err_max_deg;
  j["max_speed_mps"] = st.max_speed_xy;
  j["max_joint_speed_last_s"] = st.max_joint_speed_last_s;
  j["rt_priority"] = st.rt_priority;
  j["memory_locked"] = memory_locked.load();
  j["realtime_setup"] = {{"wbc_sched_fifo", st.rt_priority},
                         {"wbc_priority", loop.rt_priority},
                         {"wbc_cpu", loop.cpu},
                         {"wbc_cpu_exclusive", wbc_cpu_exclusive},
                         {"threads_sharing_wbc_cpu", sharing_wbc_cpu},
                         {"memory_locked", memory_locked.load()},
                         {"mlock_error", mlock_error ? std::string(std::strerror(mlock_error)) : std::string()}};
  j["timing_messages"] = publisher.messagesPublished();
  j["command_digest"] = hex64(st.command_digest);
  if (extension) j.update(nlohmann::json::parse(extension->summaryJson()));
  return j.dump();
}

}  // namespace stride::runtime
