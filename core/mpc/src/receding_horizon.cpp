#include "stride/mpc/receding_horizon.hpp"

#include <stride/init/naive_guess.hpp>
#include <stride/planner/euler.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace stride::mpc {

using planner::BaseState;
using planner::FootPhase;
using planner::PlanSample;

namespace {

double wrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Vec3 eulerOf(const Eigen::Matrix3d& R) {
  // ZYX: R = Rz(yaw) Ry(pitch) Rx(roll).
  return Vec3(std::atan2(R(2, 1), R(2, 2)), -std::asin(std::clamp(R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0)));
}

// Stance z on the terrain surface (the planner's stance constraint), xy as measured.
Vec3 onTerrain(const Vec3& p, const terrain::Terrain& t, double radius) {
  return Vec3(p.x(), p.y(), t.height(p.x(), p.y()) + radius);
}

// A swing foot taken from the previous plan, lifted onto the surface of this cycle's terrain where
// the plan's sample lies below it: that plan was made on an older map, or its path cut a corner
// between the planner's path samples. Rejecting the task instead (Task::validate) left the robot
// on the old plan, whose swing went on into the riser (trot, stair-step course 2: two cycles
// rejected at 4.0 s, LF 3.2 cm below the mapped surface at a riser, then a fall on its shank).
Vec3 notBelowTerrain(const Vec3& p, const terrain::Terrain& t, double radius) {
  return Vec3(p.x(), p.y(), std::max(p.z(), t.height(p.x(), p.y()) + radius));
}

constexpr double kMinRemainingSwing = 0.005;  // s: a swing this close to touchdown counts as landed
// s: a swing that began less than this before the plan's start is planned again from its stance.
// As a fixed swing it would be one cubic from the foot's place (still on the ground, at rest) to
// its landing: no lift at all, the foot dragged over the ground without support (seen in real
// time, where a lift-off at its lower bound fell on the next plan's start).
constexpr double kMinElapsedSwing = 0.005;
constexpr double kMaxExtrapolatedAcc = 6.0;      // m/s^2
constexpr double kMaxExtrapolatedAngAcc = 10.0;  // rad/s^2

}  // namespace

Measurement measure(const wbc::WbcState& st, const robot::RobotDescription& robot, const planner::PlannerModel& model) {
  Measurement m;
  m.t = st.time;
  const Eigen::Matrix3d R = st.base_quat.normalized().toRotationMatrix();
  const Vec3 c = R * model.com_base;
  const Vec3 w = R * st.base_ang_vel;
  m.com.position = st.base_pos + c;
  m.com.linear_velocity = st.base_lin_vel + w.cross(c);
  m.com.euler = eulerOf(R);
  m.com.angular_velocity = w;
  for (int i = 0; i < kNumFeet; ++i) {
    m.foot[static_cast<size_t>(i)] = st.base_pos + R * robot.footPositionBase(i, st.q.segment<3>(3 * i));
    m.contact[static_cast<size_t>(i)] = st.foot_contact[static_cast<size_t>(i)];
  }
  return m;
}

BaseState predictBase(const MpcPlan& plan, double t_next, const Measurement& now, const PredictionGains& a) {
  const PlanSample ref_next = plan.sample(t_next), ref_now = plan.sample(now.t);
  BaseState p;
  p.position = ref_next.base_position + a.position * (now.com.position - ref_now.base_position);
  p.linear_velocity = ref_next.base_linear_velocity + a.linear_velocity * (now.com.linear_velocity - ref_now.base_linear_velocity);
  p.angular_velocity =
      ref_next.base_angular_velocity + a.angular_velocity * (now.com.angular_velocity - ref_now.base_angular_velocity);
  for (int k = 0; k < 3; ++k) p.euler[k] = ref_next.base_euler[k] + a.orientation * wrapAngle(now.com.euler[k] - ref_now.base_euler[k]);
  return p;
}

planner::Goal segmentGoal(const BaseState& start, const UserGoal& goal, const SegmentLimits& lim, bool* clamped) {
  if (!(lim.max_distance > 0.0) || !(lim.lateral() > 0.0) || !(lim.backward_fraction > 0.0) || !(lim.max_yaw > 0.0) ||
      !(lim.turn_share >= 0.0 && lim.turn_share < 1.0))
    throw std::invalid_argument("segmentGoal: segment limits must be positive and turn_share in [0, 1) (max_distance " +
                                std::to_string(lim.max_distance) + ", lateral " + std::to_string(lim.lateral()) + ", max_yaw " +
                                std::to_string(lim.max_yaw) + ", turn_share " + std::to_string(lim.turn_share) +
                                ", backward_fraction " + std::to_string(lim.backward_fraction) + ")");
  bool c = false;
  double dyaw = wrapAngle(goal.yaw - start.euler[2]);
  if (std::abs(dyaw) > lim.max_yaw) {
    dyaw = std::copysign(lim.max_yaw, dyaw);
    c = true;
  }
  // Translation within an ellipse (forward, lateral) in the heading halfway through the turn,
  // shrunk by the share of the segment's range of motion the turn takes.
  Vec2 d(goal.x - start.position.x(), goal.y - start.position.y());
  const double mid_yaw = start.euler[2] + 0.5 * dyaw;
  const double cy = std::cos(mid_yaw), sy = std::sin(mid_yaw);
  const double fwd = cy * d.x() + sy * d.y(), lat = -sy * d.x() + cy * d.y();
  const double turn = dyaw / lim.max_yaw;
  const double budget = std::sqrt(1.0 - lim.turn_share * turn * turn);
  const double r = std::hypot(fwd / (fwd >= 0.0 ? lim.max_distance : lim.backward_fraction * lim.max_distance), lat / lim.lateral());
  if (r > budget) {
    d *= budget / r;
    c = true;
  }
  planner::Goal g;
  g.x = start.position.x() + d.x();
  g.y = start.position.y() + d.y();
  g.yaw = start.euler[2] + dyaw;
  g.stop = !c;
  if (clamped) *clamped = c;
  return g;
}

PlanPhase phaseAt(const planner::FootSchedule& s, double tau) {
  if (s.starts_in_swing && tau < s.window_start) return PlanPhase::kFixedSwing;
  if (tau < s.lift_off) return PlanPhase::kStance1;
  if (tau < s.touchdown) return PlanPhase::kSwing;
  return PlanPhase::kStance2;
}

planner::Task nextTask(const MpcPlan* prev, double t_next, const Measurement& now, const BaseState& predicted,
                       const planner::Goal& goal, terrain::TerrainPtr terrain, const GaitConfig& gait,
                       const planner::PlannerModel& model, const planner::PlannerParams& params) {
  planner::Task task;
  task.terrain = std::move(terrain);
  task.horizon = gait.horizon;
  task.gait = gait.timing;
  task.start = predicted;
  task.goal = goal;
  const terrain::Terrain& ter = *task.terrain;
  const double T = gait.horizon;
  const double cycle = (1.0 - gait.timing.cycle_factor) * T;
  const double stance_time = gait.timing.duty_factor * cycle;
  // A lift-off planned `rel` s after t_next, moved towards the gait clock's nearest lift-off of
  // foot i by at most the duration window (unchanged when the clock is off).
  auto towardsClock = [&](int i, double rel) {
    if (!gait.clock_lift_offs || !(cycle > 0.0)) return rel;
    const double phase = gait.clock_origin + gait.timing.offsets[static_cast<size_t>(i)] * T;
    const double t = t_next + rel;
    const double nearest = phase + std::round((t - phase) / cycle) * cycle;
    return rel + std::clamp(nearest - t, -params.duration_window, params.duration_window);
  };
  for (int i = 0; i < kNumFeet; ++i) {
    planner::FootState& f = task.feet[static_cast<size_t>(i)];
    const Vec3& measured = now.foot[static_cast<size_t>(i)];
    const bool in_contact = now.contact[static_cast<size_t>(i)];
    if (!prev) {
      f.phase = FootPhase::kStance;
      f.position = onTerrain(measured, ter, model.foot_radius);
      f.time_in_phase = 0.0;
      continue;
    }
    const planner::FootSchedule s = prev->solution.schedule(i);
    const double tau = t_next - prev->t0, tau_now = now.t - prev->t0;
    PlanPhase ph = phaseAt(s, tau);
    const PlanSample ps = prev->sample(t_next);
    double landing = 0.0;  // s from t_next until this foot's current or next stance starts
    if (ph == PlanPhase::kSwing && s.touchdown - tau < kMinRemainingSwing) ph = PlanPhase::kStance2;
    if (ph == PlanPhase::kSwing && tau - s.lift_off < kMinElapsedSwing) ph = PlanPhase::kStance1;
    if (ph == PlanPhase::kFixedSwing && s.window_start - tau < kMinRemainingSwing) ph = PlanPhase::kStance1;
    switch (ph) {
      case PlanPhase::kFixedSwing: {
        const planner::FootState& f0 = prev->start_feet[static_cast<size_t>(i)];
        f.phase = FootPhase::kSwing;
        f.swing_duration = f0.swing_duration;
        f.time_in_phase = f0.time_in_phase + tau;
        f.touchdown_xy = f0.touchdown_xy;
        f.position = notBelowTerrain(ps.foot_position[static_cast<size_t>(i)], ter, model.foot_radius);
        f.velocity = ps.foot_velocity[static_cast<size_t>(i)];
        landing = s.window_start - tau;
        break;
      }
      case PlanPhase::kSwing:
        f.phase = FootPhase::kSwing;
        f.swing_duration = s.touchdown - s.lift_off;
        f.time_in_phase = tau - s.lift_off;
        f.touchdown_xy = s.stance2.head<2>();
        f.position = notBelowTerrain(ps.foot_position[static_cast<size_t>(i)], ter, model.foot_radius);
        f.velocity = ps.foot_velocity[static_cast<size_t>(i)];
        landing = s.touchdown - tau;
        break;
      case PlanPhase::kStance1:
      case PlanPhase::kStance2: {
        const bool first = ph == PlanPhase::kStance1;
        const double began = first ? s.window_start : s.touchdown;
        f.phase = FootPhase::kStance;
        f.time_in_phase = std::max(0.0, tau - began);
        // alpha = 1: the foot is in this same stance now and stays in it: take where it is.
        const bool same_stance_now = in_contact && phaseAt(s, tau_now) == ph;
        const Vec3 planned = first ? s.stance1 : s.stance2;
        f.position = onTerrain(same_stance_now ? measured : planned, ter, model.foot_radius);
        if (first) {
          // Keep the previous plan's lift-off.
          task.gait.offsets[static_cast<size_t>(i)] = std::clamp(towardsClock(i, s.lift_off - tau) / T, params.lift_off_margin / T, 1.0);
          continue;
        }
        landing = began - tau;  // <= 0: already down
        break;
      }
    }
    // The next lift-off continues the periodic gait: one stance after this foot lands.
    task.gait.offsets[static_cast<size_t>(i)] =
        std::clamp(towardsClock(i, landing + stance_time) / T, (std::max(landing, 0.0) + params.min_stance) / T, 1.0);
  }
  return task;
}

Measurement measurementOnPlan(const MpcPlan& plan, double t) {
  const PlanSample s = plan.sample(t);
  Measurement m;
  m.t = t;
  m.com.position = s.base_position;
  m.com.euler = s.base_euler;
  m.com.linear_velocity = s.base_linear_velocity;
  m.com.angular_velocity = s.base_angular_velocity;
  m.foot = s.foot_position;
  m.contact = s.contact;
  return m;
}

Measurement measurementAtTaskStart(const planner::Task& task, double t) {
  Measurement m;
  m.t = t;
  m.com = task.start;
  for (size_t i = 0; i < m.foot.size(); ++i) {
    m.foot[i] = task.feet[i].position;
    m.contact[i] = task.feet[i].phase == planner::FootPhase::kStance;
  }
  return m;
}

Vec2 stepClearFoothold(const terrain::Terrain& ter, const Vec2& nominal, const Vec2& heading, const StepClearance& c) {
  const double n = heading.norm();
  if (!(n > 0.0)) return nominal;
  const Vec2 u = heading / n;
  const int reach = static_cast<int>(std::ceil((c.max_shift + c.riser_margin) / c.probe_step));
  // Heights along the heading through the nominal point, at probe_step spacing.
  std::vector<double> h(static_cast<size_t>(2 * reach + 1));
  double lo = 1e300, hi = -1e300;
  for (int k = -reach; k <= reach; ++k) {
    const Vec2 p = nominal + (k * c.probe_step) * u;
    const double z = ter.height(p.x(), p.y());
    h[static_cast<size_t>(k + reach)] = z;
    lo = std::min(lo, z);
    hi = std::max(hi, z);
  }
  if (hi - lo < c.step) return nominal;  // no step anywhere near: flat ground keeps the nominal
  const int edge = static_cast<int>(std::lround(c.edge_margin / c.probe_step));
  const int riser = static_cast<int>(std::lround(c.riser_margin / c.probe_step));
  auto clear = [&](int k) {
    const double z0 = h[static_cast<size_t>(k + reach)];
    for (int j = -riser; j <= riser; ++j) {
      const int q = k + j;
      if (q < -reach || q > reach) continue;
      const double dz = h[static_cast<size_t>(q + reach)] - z0;
      if (std::abs(j) <= edge && std::abs(dz) > c.flat_tolerance) return false;
      if (dz > c.step) return false;
    }
    return true;
  };
  const int max_k = static_cast<int>(std::floor(c.max_shift / c.probe_step + 1e-9));
  for (int k = 0; k <= max_k; ++k) {
    if (clear(k)) return nominal + (k * c.probe_step) * u;  // forward first: the robot moves that way
    if (k > 0 && clear(-k)) return nominal - (k * c.probe_step) * u;
  }
  return nominal;
}

std::vector<double> heuristicGuess(const planner::TrajectoryProblem& problem, const MpcPlan* prev, double t_next,
                                   const HeuristicGuessOptions& options) {
  std::vector<double> x = init::naiveGuess(problem);
  if (!prev || !prev->solution.valid()) return x;
  const planner::ProblemLayout& L = *problem.layout();
  const double shift = t_next - prev->t0;
  const double dt = L.horizon / (L.num_base_nodes - 1);
  const double yaw0 = problem.task().start.euler[2];
  auto put = [&](int k, const Vec3& r, const Vec3& v, const Vec3& e, const Vec3& ed) {
    for (int d = 0; d < 3; ++d) {
      x[static_cast<size_t>(L.baseVar(k, planner::base_var::kPos + d))] = r[d];
      x[static_cast<size_t>(L.baseVar(k, planner::base_var::kVel + d))] = v[d];
      x[static_cast<size_t>(L.baseVar(k, planner::base_var::kEuler + d))] = e[d];
      x[static_cast<size_t>(L.baseVar(k, planner::base_var::kEulerRate + d))] = ed[d];
    }
  };
  auto get = [&](int k, int comp) {
    return Vec3(x[static_cast<size_t>(L.baseVar(k, comp))], x[static_cast<size_t>(L.baseVar(k, comp + 1))],
                x[static_cast<size_t>(L.baseVar(k, comp + 2))]);
  };
  // Nodes 1.. that the previous plan covers: its values (node 0 is the initial state itself).
  // Not its final node: nothing bounds the acceleration at the end of its last polynomial (seen:
  // continued from there, the guess's base rose 0.4 m over the last 0.1 s, and feet ended out of
  // their range of motion: guess violations of 20-250).
  int last = 0;
  PlanSample at_last = prev->solution.sample(shift);
  for (int k = 1; k < L.num_base_nodes; ++k) {
    const double tau = shift + k * dt;
    if (tau > prev->solution.horizon() - 0.5 * dt) break;
    const PlanSample s = prev->solution.sample(tau);
    Vec3 e = s.base_euler;
    e[2] = yaw0 + wrapAngle(e[2] - yaw0);
    const Vec3 ed = planner::euler::rateMatrix<double>(e).lu().solve(s.base_angular_velocity);
    put(k, s.base_position, s.base_linear_velocity, e, ed);
    last = k;
    at_last = s;
  }
  // The rest, towards the goal: a cubic per coordinate that continues the previous plan's
  // position, velocity and acceleration at the last reused node (so the guess keeps the base
  // acceleration continuous: Hermite splines sampled from one cubic reproduce it) and ends at
  // a blend of straight extrapolation and the segment goal: over a short remainder (10 Hz: one
  // 0.1 s polynomial) reaching the goal would take large accelerations the forces do not have,
  // so the goal constraint is left for the solver; over a long one (1 Hz walk) it is reached.
  const int N = L.num_base_nodes - 1;
  if (last > 0 && last < N) {
    const Vec3 r0 = get(last, planner::base_var::kPos), v0 = get(last, planner::base_var::kVel);
    const Vec3 e0 = get(last, planner::base_var::kEuler), ed0 = get(last, planner::base_var::kEulerRate);
    // Bounded: a trot's base accelerates by a few m/s^2; the previous plan's last polynomials
    // are only loosely held by its constraints and carried 10-80 m/s^2 into the extrapolation.
    auto bounded = [](const Vec3& a, double limit) { return a.norm() > limit ? Vec3(a * (limit / a.norm())) : a; };
    const Vec3 a0 = bounded(at_last.base_linear_acceleration, kMaxExtrapolatedAcc);
    const Eigen::Matrix3d M = planner::euler::rateMatrix<double>(e0);
    const Vec3 edd0 = bounded(M.lu().solve(at_last.base_angular_acceleration - planner::euler::rateMatrixDot<double>(e0, ed0) * ed0),
                              kMaxExtrapolatedAngAcc);
    const double S = (N - last) * dt;
    const double lambda = std::min(1.0, (S / 0.5) * (S / 0.5));
    const Vec3 r_extra = r0 + v0 * S + 0.5 * a0 * S * S, e_extra = e0 + ed0 * S + 0.5 * edd0 * S * S;
    const Vec3 r1 = r_extra + lambda * (get(N, planner::base_var::kPos) - r_extra);
    const Vec3 e1 = e_extra + lambda * (get(N, planner::base_var::kEuler) - e_extra);
    const Vec3 cr = (r1 - r_extra) / (S * S * S), ce = (e1 - e_extra) / (S * S * S);
    for (int k = last + 1; k <= N; ++k) {
      const double t = (k - last) * dt;
      put(k, r0 + v0 * t + 0.5 * a0 * t * t + cr * t * t * t, v0 + a0 * t + 3.0 * cr * t * t,
          e0 + ed0 * t + 0.5 * edd0 * t * t + ce * t * t * t, ed0 + edd0 * t + 3.0 * ce * t * t);
    }
  }
  // Feet whose current stance is the previous plan's first stance keep that plan's lift-off,
  // swing (duration, apex) and landing: the overlapping part of the solution, reused.
  std::array<bool, kNumFeet> reused{};
  for (int i = 0; i < kNumFeet; ++i) {
    const planner::FootLayout& f = L.feet[static_cast<size_t>(i)];
    if (f.starts_in_swing) continue;
    const planner::FootSchedule sp = prev->solution.schedule(i);
    if (phaseAt(sp, shift) != PlanPhase::kStance1) continue;
    double* b = x.data() + f.offset;
    const double st1 = sp.lift_off - shift - f.t_start, sw = sp.touchdown - sp.lift_off;
    if (!(st1 > 0.0) || sp.touchdown - shift >= L.horizon) continue;
    reused[static_cast<size_t>(i)] = true;
    b[planner::foot_var::kStance1Duration] = st1;
    b[planner::foot_var::kSwingDuration] = sw;
    const PlanSample apex = prev->solution.sample(sp.lift_off + 0.5 * sw);
    for (int d = 0; d < 3; ++d) b[planner::foot_var::kApexPos + d] = apex.foot_position[static_cast<size_t>(i)][d];
    for (int d = 0; d < 2; ++d) b[planner::foot_var::kApexVelXY + d] = apex.foot_velocity[static_cast<size_t>(i)][d];
    const auto& pv = prev->solution.variables();
    const planner::FootLayout& pf = prev->solution.layout().feet[static_cast<size_t>(i)];
    b[planner::foot_var::kTouchdownVz] = pv[static_cast<size_t>(pf.offset + planner::foot_var::kTouchdownVz)];
    for (int d = 0; d < 3; ++d) b[planner::foot_var::kStance2Pos + d] = sp.stance2[d];
  }
  // The other feet's new footholds: the naive guess put them at nominal under its straight line
  // to the goal, not under this base (which continues the previous plan's motion); re-placed
  // under this base. Measured only together with the two fixes above (lockstep trot: worst
  // guess violation 222 -> 16.4, none in range of motion), not on its own.
  const terrain::Terrain& ter = *L.terrain;
  auto baseAt = [&](double t) {
    const double u = std::clamp(t / dt, 0.0, static_cast<double>(N));
    const int k = std::min(static_cast<int>(std::floor(u)), N - 1);
    const double w = u - k;
    const Vec3 r = (1.0 - w) * get(k, planner::base_var::kPos) + w * get(k + 1, planner::base_var::kPos);
    const double yaw = (1.0 - w) * get(k, planner::base_var::kEuler).z() + w * get(k + 1, planner::base_var::kEuler).z();
    return std::make_pair(r, yaw);
  };
  for (int i = 0; i < kNumFeet; ++i) {
    if (reused[static_cast<size_t>(i)]) continue;
    const planner::FootLayout& f = L.feet[static_cast<size_t>(i)];
    double* b = x.data() + f.offset;
    const double t_td = f.t_start + b[planner::foot_var::kStance1Duration] + b[planner::foot_var::kSwingDuration];
    if (!(t_td < L.horizon)) continue;
    const auto [r, yaw] = baseAt(0.5 * (t_td + L.horizon));
    const Eigen::Vector2d nx = Eigen::Rotation2Dd(yaw) * Eigen::Vector2d(L.model.nominal_foot[i].x(), L.model.nominal_foot[i].y());
    const Vec2 nominal_xy(r.x() + nx.x(), r.y() + nx.y());
    // Hind feet only: the hind knees point forwards, so a hind shank leans over a riser ahead
    // (trot on step_up_0.20: LH landed 5.9 cm before the riser and its shank hit the corner);
    // moving the front landings too fell sooner (a front foot dragged onto the edge).
    const bool hind = options.hind_step_clearance && i >= 2;
    const Vec2 xy = hind ? stepClearFoothold(ter, nominal_xy, Vec2(std::cos(yaw), std::sin(yaw)), options.clearance) : nominal_xy;
    // Same apex height above the footholds as the naive guess gave; centred between them.
    planner::moveLanding(L, i, Vec3(xy.x(), xy.y(), ter.height(xy.x(), xy.y()) + L.model.foot_radius), x.data());
  }
  // Forces where the previous plan covers them: its force (and rate) at each force node's time,
  // so the reused base accelerations come with the forces that made them.
  const double mg = L.model.mass * L.model.gravity;
  for (int i = 0; i < kNumFeet; ++i) {
    const planner::FootLayout& f = L.feet[static_cast<size_t>(i)];
    const double* params = x.data() + f.offset;
    for (int j = 0; j < f.force.numPhases(); ++j) {
      const auto& phase = f.force.phase(j);
      if (!phase.contact || phase.polys.empty()) continue;
      const double t0 = f.force.phaseStart(params, j), d = f.force.phaseDuration(params, j);
      const double n = static_cast<double>(phase.polys.size());
      for (size_t p = 0; p < phase.polys.size(); ++p) {
        for (int end = 0; end < 2; ++end) {
          const stride::spline::SplineNode& node = f.force.node(phase.polys[p][static_cast<size_t>(end)]);
          const double t = t0 + (static_cast<double>(p) + end) * d / n;
          const double tau = t + shift;
          if (tau < 0.0 || tau > prev->solution.horizon()) continue;
          const double h = 1e-4;
          const Vec3 fv = prev->solution.sample(tau).foot_force[static_cast<size_t>(i)] / mg;
          const Vec3 fd = (prev->solution.sample(std::min(tau + h, prev->solution.horizon())).foot_force[static_cast<size_t>(i)] -
                           prev->solution.sample(std::max(tau - h, 0.0)).foot_force[static_cast<size_t>(i)]) /
                          (2.0 * h * mg);
          for (int c = 0; c < 3; ++c) {
            if (node.value_param[static_cast<size_t>(c)] != stride::spline::kConstant)
              x[static_cast<size_t>(f.offset + node.value_param[static_cast<size_t>(c)])] = fv[c];
            if (node.deriv_param[static_cast<size_t>(c)] != stride::spline::kConstant)
              x[static_cast<size_t>(f.offset + node.deriv_param[static_cast<size_t>(c)])] = fd[c];
          }
        }
      }
    }
  }
  return x;
}

planner::InitialStateTarget targetFor(const planner::Task& task) { return planner::initialStateTargetFromTask(task); }

std::array<double, kNumFeet> touchdownSpeeds(const planner::Solution& solution) {
  std::array<double, kNumFeet> v{};
  const planner::ProblemLayout& L = solution.layout();
  for (int i = 0; i < kNumFeet; ++i)
    v[static_cast<size_t>(i)] = std::max(0.0, -solution.variables()[static_cast<size_t>(L.footVar(i, planner::foot_var::kTouchdownVz))]);
  return v;
}

void FlightSwing::sample(double t, Vec3* p, Vec3* v, Vec3* a) const {
  const double T = 0.5 * (t_touch - t_lift);
  const bool first = t < t_lift + T;
  const double u = std::clamp((t - (first ? t_lift : t_lift + T)) / T, 0.0, 1.0);
  const Vec3 &x0 = first ? p_lift : p_apex, &x1 = first ? p_apex : p_touch;
  const Vec3 v0 = first ? Vec3::Zero() : v_apex, v1 = first ? v_apex : v_touch;
  const double u2 = u * u, u3 = u2 * u;
  *p = (2 * u3 - 3 * u2 + 1) * x0 + T * (u3 - 2 * u2 + u) * v0 + (-2 * u3 + 3 * u2) * x1 + T * (u3 - u2) * v1;
  *v = ((6 * u2 - 6 * u) * x0 + (-6 * u2 + 6 * u) * x1) / T + (3 * u2 - 4 * u + 1) * v0 + (3 * u2 - 2 * u) * v1;
  *a = ((12 * u - 6) * x0 + (-12 * u + 6) * x1) / (T * T) + ((6 * u - 4) * v0 + (6 * u - 2) * v1) / T;
}

PlanSample MpcPlan::sample(double t) const {
  PlanSample s = solution.sample(t - t0);
  for (int i = 0; i < kNumFeet; ++i) {
    const size_t k = static_cast<size_t>(i);
    if (flight_swing[k].covers(t)) flight_swing[k].sample(t, &s.foot_position[k], &s.foot_velocity[k], &s.foot_acceleration[k]);
  }
  return s;
}

FlightSwing swingInFlight(const MpcPlan& plan, int foot, double t) {
  const size_t k = static_cast<size_t>(foot);
  if (plan.flight_swing[k].covers(t)) return plan.flight_swing[k];
  FlightSwing f;
  const planner::FootSchedule s = plan.solution.schedule(foot);
  if (phaseAt(s, t - plan.t0) != PlanPhase::kSwing) return f;
  const planner::ProblemLayout& L = plan.solution.layout();
  const std::vector<double>& x = plan.solution.variables();
  auto var = [&](int local) { return x[static_cast<size_t>(L.footVar(foot, local))]; };
  f.valid = true;
  f.t_lift = plan.t0 + s.lift_off;
  f.t_touch = plan.t0 + s.touchdown;
  f.p_lift = s.stance1;
  f.p_touch = s.stance2;
  f.p_apex = Vec3(var(planner::foot_var::kApexPos), var(planner::foot_var::kApexPos + 1), var(planner::foot_var::kApexPos + 2));
  f.v_apex = Vec3(var(planner::foot_var::kApexVelXY), var(planner::foot_var::kApexVelXY + 1), 0.0);
  f.v_touch = Vec3(0.0, 0.0, var(planner::foot_var::kTouchdownVz));
  return f;
}

bool unevenUnder(const FlightSwing& swing, const terrain::Terrain& terrain, double foot_radius) {
  double lo = 1e300, hi = -1e300;
  const int n = 20;
  for (int k = 0; k <= n; ++k) {
    const Vec3 p = swing.p_lift + (swing.p_touch - swing.p_lift) * (static_cast<double>(k) / n);
    const double h = terrain.clearanceSample(p.x(), p.y(), foot_radius).height;
    lo = std::min(lo, h);
    hi = std::max(hi, h);
  }
  return hi - lo > 0.01;
}

wbc::WbcReference toReference(const MpcPlan& plan, double t, const planner::PlannerModel& model) {
  const PlanSample s = plan.sample(t);
  wbc::WbcReference r;
  const Eigen::Matrix3d R = planner::euler::rotation<double>(s.base_euler);
  const Vec3 c = R * model.com_base;
  const Vec3& w = s.base_angular_velocity;
  const Vec3& wd = s.base_angular_acceleration;
  r.base_pos = s.base_position - c;
  r.base_lin_vel = s.base_linear_velocity - w.cross(c);
  r.base_lin_acc = s.base_linear_acceleration - wd.cross(c) - w.cross(w.cross(c));
  r.base_quat = Eigen::Quaterniond(R);
  r.base_ang_vel = w;
  r.base_ang_acc = wd;
  const terrain::Terrain& ter = *plan.solution.layout().terrain;
  for (int i = 0; i < kNumFeet; ++i) {
    const size_t k = static_cast<size_t>(i);
    r.foot_pos[k] = s.foot_position[k];
    r.foot_vel[k] = s.foot_velocity[k];
    r.foot_acc[k] = s.foot_acceleration[k];
    r.contact[k] = s.contact[k];
    r.foot_force[k] = s.foot_force[k];
    r.contact_normal[k] = ter.normal(s.foot_position[k].x(), s.foot_position[k].y());
    r.touchdown_speed[k] = plan.touchdown_speed[k];
  }
  return r;
}

}  // namespace stride::mpc
