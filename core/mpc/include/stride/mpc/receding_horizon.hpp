#pragma once
// The receding-horizon side of the planner (paper Sec. III-B, III-D), pure and single-threaded:
// what the MPC thread does each cycle between reading the robot and calling Ipopt.
//   measurement (robot state, FK)  ->  predicted initial state (eq. 3-4)
//   previous plan + prediction     ->  next Task (constant-size segment: feet mid-swing keep it)
//   previous plan + Task           ->  heuristic initial guess (reuse the overlap, interpolate the rest)
//   solved plan                    ->  WbcReference at any time (base origin, not CoM)

#include <stride/planner/problem.hpp>
#include <stride/planner/solution.hpp>
#include <stride/planner/solver.hpp>
#include <stride/robot/robot_description.hpp>
#include <stride/wbc/types.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace stride::mpc {

using planner::Vec2;
using planner::Vec3;
inline constexpr int kNumFeet = planner::kNumFeet;

// A swing as it was planned before it lifted off (absolute times, apex at the middle): lift-off
// at rest -> apex (horizontal velocity) -> touchdown, two cubic Hermite pieces like the
// planner's. A swing in flight at a plan's start keeps this path: the planner re-optimizes only
// what follows its landing and stands in for it with one cubic from the foot's state to the
// touchdown, which cut the corner of a 0.20 m step's edge and caught the riser.
struct FlightSwing {
  bool valid = false;
  double t_lift = 0.0, t_touch = 0.0;
  Vec3 p_lift = Vec3::Zero(), p_apex = Vec3::Zero(), v_apex = Vec3::Zero(), p_touch = Vec3::Zero(),
       v_touch = Vec3::Zero();
  bool covers(double t) const { return valid && t >= t_lift && t < t_touch; }
  void sample(double t, Vec3* p, Vec3* v, Vec3* a) const;
};

// A plan as the runtime holds it: a solution whose t = 0 is the absolute time t0 (runtime clock).
struct MpcPlan {
  double t0 = 0.0;
  int64_t cycle = 0;
  planner::Solution solution;
  std::array<double, kNumFeet> touchdown_speed{};  // planned downward speed at each foot's touchdown
  std::array<planner::FootState, kNumFeet> start_feet{};  // the task's feet (for swings in flight at t0)
  std::array<FlightSwing, kNumFeet> flight_swing{};       // feet in flight at t0: their planned path
  double startTime() const { return t0; }
  double endTime() const { return t0 + solution.horizon(); }
  bool covers(double t) const { return solution.valid() && t >= t0 - 1e-9 && t <= endTime() + 1e-9; }
  planner::PlanSample sample(double t) const;
};

// The path of foot i's swing in `plan` if the foot is in swing at time t (a swing the plan
// planned, or one it kept from before), else invalid.
FlightSwing swingInFlight(const MpcPlan& plan, int foot, double t);
// Whether the terrain under the swing's line from lift-off to touchdown (widened by the foot,
// Terrain::clearanceSample) varies by more than 1 cm.
bool unevenUnder(const FlightSwing& swing, const terrain::Terrain& terrain, double foot_radius);

// The robot now, in the planner's terms: CoM state (world) and feet (world) from the measured
// base pose, joints and forward kinematics.
struct Measurement {
  double t = 0.0;
  planner::BaseState com;
  std::array<Vec3, kNumFeet> foot = wbc::zeroFeet();  // (FootArray{} would leave them uninitialized)
  std::array<bool, kNumFeet> contact{};
};
Measurement measure(const wbc::WbcState& state, const robot::RobotDescription& robot, const planner::PlannerModel& model);
// The measurement of a robot that follows `plan` exactly (at time t): for perfect-tracking
// experiments and tests of the receding-horizon loop.
Measurement measurementOnPlan(const MpcPlan& plan, double t);
// The robot where a task starts (CoM state, feet, contact = stance), measured at time t.
Measurement measurementAtTaskStart(const planner::Task& task, double t = 0.0);

// eq. (3)-(4): chi_hat(t_next) = chi*(t_next) + alpha (chi(t) - chi*(t)), per base component.
// Velocities 0.25 (0.5 before). In lockstep the last in-solver refresh comes after Ipopt's last
// step, so the returned plan misses the newest target by what the prediction moved in that 5 ms;
// with 0.5, 2-6 of 135 flat_goal_3m cycles were rejected for initial_base at 1.0-1.5 x its 2 cm
// limit (velocity errors jumping at touchdowns, presumably), with 0.25 none.
// Session 6 (measured, not adopted): after the 150 N push the plans start 0.3-0.45 m/s slower
// sideways than the robot (0.25 of the error taken), the WBC's base PD then asks 15-21 m/s^2, its
// QP holds a planned-stance foot at its 2 N floor and the lone diagonal takes 750 N at the next
// lift-off. Push survival over noise seeds 1-4 x both KKT variants of session 5: these gains 3 of
// 8, velocity gains 1 5 of 8 (and the fast-KKT 5.5 min run and terrain-offset seed 3 reach), but
// with 1 the walk standing at its goal moves its joints at 4.8 rad/s and N = 10 falls back in
// 2 of 81 cycles; gains raised only where more than 0.05 m/s / 0.1 rad/s would be left out: 5 of 8,
// walk 8 of 257 fallbacks. The push outcome is a coin flip under rounding in every variant.
struct PredictionGains {
  double position = 0.5;
  double orientation = 0.5;
  double linear_velocity = 0.25;
  double angular_velocity = 0.25;
};
planner::BaseState predictBase(const MpcPlan& plan, double t_next, const Measurement& now, const PredictionGains& alpha);

// The user's SE(2) goal, clamped to what one segment can reach from `start` (the planner rejects
// goals out of reach; far goals become a mid-motion goal on the way). clamped: set when it was.
// The yaw step is clamped to max_yaw; the translation, in the heading halfway through the turn,
// to the ellipse (f/F)^2 + (l/max_lateral)^2 <= 1 - turn_share (yaw/max_yaw)^2 with F =
// max_distance forward, backward_fraction max_distance backward: a turning segment gets less of
// the trot's range of motion for stepping (flat_side_turn fell with a full-speed sidestep plus a
// full-speed turn), and a straight one keeps the whole. Backward is limited since a long run
// fell after a plan walked backward at 0.9 m/s towards a goal within the (then symmetric) limit.
struct SegmentLimits {
  double max_distance = 0.6;   // m per segment (over the horizon), forward
  double max_lateral = -1.0;   // m per segment sideways; < 0: lateral_fraction * max_distance
  double lateral_fraction = 0.5;
  double backward_fraction = 0.5;  // backward limit: this fraction of max_distance
  double max_yaw = 0.5;        // rad per segment
  double turn_share = 0.75;    // in [0, 1)
  double lateral() const { return max_lateral >= 0.0 ? max_lateral : lateral_fraction * max_distance; }
};
struct UserGoal {
  double x = 0.0, y = 0.0, yaw = 0.0;
};
planner::Goal segmentGoal(const planner::BaseState& start, const UserGoal& goal, const SegmentLimits& limits, bool* clamped);

// Phase of a foot in a plan at plan time tau.
enum class PlanPhase { kFixedSwing, kStance1, kSwing, kStance2 };  // kFixedSwing: in flight at the plan's t0
PlanPhase phaseAt(const planner::FootSchedule& s, double tau);

struct GaitConfig {
  double horizon = 1.2;  // s
  planner::GaitTiming timing;
  // On: each task's lift-offs are pulled, by at most the planner's duration_window, towards a
  // periodic clock (foot i at clock_origin + offsets[i] horizon + k cycle). Off, each foot's
  // lift-offs continue the previous plan's, which the planner moves by up to the window every
  // cycle: over a step the trot's diagonal pairs drifted apart until one foot stood alone
  // (step_down_0.20). MpcController sets clock_origin at each plan from scratch.
  bool clock_lift_offs = false;
  double clock_origin = 0.0;  // s
};

// The next segment's task at t_next: the base from the prediction, each foot's phase and timing
// from the previous plan (a foot in swing keeps that swing), its position measured where it is
// in a stance that continues (alpha = 1), planned otherwise (alpha = 0), and gait offsets that
// continue the previous plan's lift-offs. Without a previous plan: all feet in stance where
// they are. Throws std::invalid_argument (from Task::validate) on an unusable state.
planner::Task nextTask(const MpcPlan* previous, double t_next, const Measurement& now, const planner::BaseState& predicted,
                       const planner::Goal& goal, terrain::TerrainPtr terrain, const GaitConfig& gait,
                       const planner::PlannerModel& model, const planner::PlannerParams& params);

// A new foothold's guess near a step: the nominal point moved along the heading to the nearest
// place (within max_shift) whose ground along the heading is flat for edge_margin either side
// and has no riser within riser_margin (a hind shank leans towards a riser ahead, a front shank
// towards one behind). Unchanged where the terrain has no step near it or no such place exists.
struct StepClearance {
  double step = 0.05;           // m: a height change at least this large is a step
  double flat_tolerance = 0.02; // m: ground within edge_margin varies less than this
  double edge_margin = 0.06;    // m
  double riser_margin = 0.12;   // m: from a riser that rises above the foothold
  double max_shift = 0.15;      // m
  double probe_step = 0.01;     // m
};
Vec2 stepClearFoothold(const terrain::Terrain& terrain, const Vec2& nominal, const Vec2& heading,
                       const StepClearance& c = {});

// The heuristic initializer (Sec. III-B): the naive periodic guess, with the base nodes that
// overlap the previous plan taken from it and the rest interpolated to the goal.
// hind_step_clearance: each new hind landing's guess is moved by stepClearFoothold (the trot's;
// the walk's map keeps feet off risers with its riser cost, and its step tests fell with this).
struct HeuristicGuessOptions {
  bool hind_step_clearance = false;
  StepClearance clearance;
};
std::vector<double> heuristicGuess(const planner::TrajectoryProblem& problem, const MpcPlan* previous, double t_next,
                                   const HeuristicGuessOptions& options = {});

// The initial-state target of a task (base and first footholds) for in-solver refreshes.
planner::InitialStateTarget targetFor(const planner::Task& task);

// Samples a plan into the controller's reference: base origin (the planner tracks the CoM),
// quaternion, world twist and accelerations, feet, contacts, forces, terrain normals, and the
// touchdown speed a late foot keeps descending with.
wbc::WbcReference toReference(const MpcPlan& plan, double t, const planner::PlannerModel& model);

// Touchdown vertical speeds of a solution (from its touchdown-velocity variables).
std::array<double, kNumFeet> touchdownSpeeds(const planner::Solution& solution);

}  // namespace stride::mpc
