#pragma once
// LCM channel names of stride: the HAL contract (robot side <-> runtime) and telemetry.
// One place, so the simulator, a driver, the runtime, the audit and lcm-spy agree.

namespace stride_lcm::channels {

// Robot side -> runtime, one robot_state_t per 2.5 ms control tick (400 Hz).
inline constexpr const char* kState = "STRIDE_STATE";
// Runtime -> robot side, one joint_command_t per state (state_seq = the state's seq).
inline constexpr const char* kCommand = "STRIDE_COMMAND";
// User or high-level planner -> MPC.
inline constexpr const char* kGoal = "STRIDE_GOAL";
// Robot side -> perception, depth_points_t at 6 Hz per sensor.
inline constexpr const char* kDepthFront = "STRIDE_DEPTH_FRONT";
inline constexpr const char* kDepthRear = "STRIDE_DEPTH_REAR";
// Telemetry from the runtime.
inline constexpr const char* kPlan = "STRIDE_PLAN";
inline constexpr const char* kSolverStats = "STRIDE_SOLVER_STATS";
inline constexpr const char* kTiming = "STRIDE_TIMING";            // timing_stats_t, window summaries
inline constexpr const char* kTimingSamples = "STRIDE_TIMING_SAMPLES";  // timing_samples_t, every tick
inline constexpr const char* kHeightMap = "STRIDE_HEIGHT_MAP";

// Control tick of the HAL contract.
inline constexpr double kControlPeriodS = 0.0025;

}  // namespace stride_lcm::channels
