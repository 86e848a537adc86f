#include <stride/init/naive_guess.hpp>

#include <stride/planner/euler.hpp>
#include <stride/spline/hermite.hpp>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>

namespace stride::init {

using namespace stride::planner;

std::vector<double> naiveGuess(const TrajectoryProblem& problem, const NaiveGuessOptions& options) {
  const ProblemLayout& L = *problem.layout();
  const Task& task = problem.task();
  const PlannerModel& m = L.model;
  const PlannerParams& prm = L.params;
  const terrain::Terrain& ter = *L.terrain;
  const double T = L.horizon;
  std::vector<double> x(L.num_variables, 0.0), lo(L.num_variables), hi(L.num_variables);
  problem.variableBounds(lo.data(), hi.data());

  // Base: straight line to the goal.
  const Vec3 r0 = task.start.position;
  const double yaw0 = task.start.euler[2];
  const double yaw1 = task.goal.yaw + 2.0 * M_PI * std::round((yaw0 - task.goal.yaw) / (2.0 * M_PI));
  auto yawAt = [&](double t) { return yaw0 + (yaw1 - yaw0) * t / T; };
  auto xyAt = [&](double t) {
    const double s = t / T;
    return Vec2(r0.x() + s * (task.goal.x - r0.x()), r0.y() + s * (task.goal.y - r0.y()));
  };
  auto nominalFoot = [&](int i, double t) {
    const double y = yawAt(t);
    const Vec2 c = xyAt(t);
    const Vec2 nx = Eigen::Rotation2Dd(y) * Vec2(m.nominal_foot[i].x(), m.nominal_foot[i].y());
    const Vec2 p = c + nx;
    return Vec3(p.x(), p.y(), ter.height(p.x(), p.y()) + m.foot_radius);
  };
  double z_goal = 0.0;
  for (int i = 0; i < kNumFeet; ++i) z_goal += nominalFoot(i, T).z() - m.foot_radius;
  z_goal = z_goal / kNumFeet + m.nominal_height;
  // A pinned final state (Goal::pin_final_state) is where the line ends, at its velocity.
  const bool pinned = task.goal.pin_final_state;
  const Vec3 e0 = task.start.euler;
  const Vec3 e1 = pinned ? Vec3(task.goal.roll, task.goal.pitch, yaw1) : Vec3(0.0, 0.0, yaw1);
  const Vec3 r1(task.goal.x, task.goal.y, pinned ? task.goal.z : z_goal);
  const Vec3 v0 = task.start.linear_velocity;
  const Vec3 ed0 = euler::rateMatrix<double>(e0).lu().solve(task.start.angular_velocity);
  const Vec3 v1 = pinned ? task.goal.linear_velocity : task.goal.stop ? Vec3::Zero() : Vec3((r1 - r0) / T);
  const Vec3 ed1 = pinned ? task.goal.euler_rate : task.goal.stop ? Vec3::Zero() : Vec3((e1 - e0) / T);
  const bool cubic = options.base_profile == NaiveGuessOptions::BaseProfile::kCubic;
  // Base acceleration of the guess at time t (for forces that match it).
  auto baseAcc = [&](double t) -> Vec3 {
    if (!cubic) return Vec3::Zero();
    const spline::HermiteBasis b = spline::hermiteBasis(std::clamp(t, 0.0, T), T);
    return b.acc.apply<Vec3>(r0, v0, r1, v1);
  };
  for (int k = 0; k < L.num_base_nodes; ++k) {
    const double s = static_cast<double>(k) / (L.num_base_nodes - 1);
    const bool first = k == 0, last = k == L.num_base_nodes - 1;
    Vec3 r = r0 + s * (r1 - r0), e = e0 + s * (e1 - e0);
    Vec3 v = (r1 - r0) / T, ed = (e1 - e0) / T;
    if (cubic) {
      const spline::HermiteBasis b = spline::hermiteBasis(s * T, T);
      r = b.pos.apply<Vec3>(r0, v0, r1, v1);
      v = b.vel.apply<Vec3>(r0, v0, r1, v1);
      e = b.pos.apply<Vec3>(e0, ed0, e1, ed1);
      ed = b.vel.apply<Vec3>(e0, ed0, e1, ed1);
    } else if (first) {
      v = v0;
      ed = ed0;
    } else if (last && (task.goal.stop || pinned)) {
      v = v1;
      ed = ed1;
    }
    for (int d = 0; d < 3; ++d) {
      x[L.baseVar(k, base_var::kPos + d)] = r[d];
      x[L.baseVar(k, base_var::kVel + d)] = v[d];
      x[L.baseVar(k, base_var::kEuler + d)] = e[d];
      x[L.baseVar(k, base_var::kEulerRate + d)] = ed[d];
    }
  }

  // Periodic gait timing (Sec. III-B), as the problem derived it from the task's gait.
  std::array<double, kNumFeet> t_lo{}, t_td{};
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L.feet[i];
    double* b = x.data() + f.offset;
    b[foot_var::kStance1Duration] = f.nominal_stance1;
    b[foot_var::kSwingDuration] = f.nominal_swing;
    t_lo[i] = f.t_start + f.nominal_stance1;
    t_td[i] = t_lo[i] + f.nominal_swing;
  }

  auto inContact = [&](int i, double t) {
    if (t < L.feet[i].t_start) return false;
    return t < t_lo[i] || t >= t_td[i];
  };

  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L.feet[i];
    const FootState& fs = task.feet[i];
    double* b = x.data() + f.offset;
    const Vec2 xy1 = f.starts_in_swing ? fs.touchdown_xy : Vec2(fs.position.x(), fs.position.y());
    const Vec3 P1(xy1.x(), xy1.y(), ter.height(xy1.x(), xy1.y()) + m.foot_radius);
    const Vec3 P2 = nominalFoot(i, 0.5 * (t_td[i] + T));
    Vec3 apex = 0.5 * (P1 + P2);
    apex.z() = std::max(P1.z(), P2.z()) + task.gait.swing_height;
    apex.z() = std::max(apex.z(), ter.height(apex.x(), apex.y()) + m.foot_radius + prm.apex_clearance + 0.02);
    const double sw = b[foot_var::kSwingDuration];
    const Vec3 va = 1.5 * (P2 - P1) / sw;
    for (int d = 0; d < 3; ++d) {
      b[foot_var::kStance1Pos + d] = P1[d];
      b[foot_var::kStance2Pos + d] = P2[d];
      b[foot_var::kApexPos + d] = apex[d];
    }
    b[foot_var::kApexVelXY] = va.x();
    b[foot_var::kApexVelXY + 1] = va.y();
    b[foot_var::kTouchdownVz] = 0.0;

    // Forces: weight shared among the feet in contact at each node's time.
    const int P = prm.force_polys_per_stance;
    const double st1 = b[foot_var::kStance1Duration], st2 = T - t_td[i];
    // In units of m g: (r'' + g z) / (g n) per foot in contact.
    auto forceAt = [&](double t) -> Vec3 {
      const double tc = std::clamp(t, 0.0, T - 1e-9);
      int n = 0;
      for (int j = 0; j < kNumFeet; ++j) n += inContact(j, tc) ? 1 : 0;
      return (baseAcc(tc) + Vec3(0, 0, m.gravity)) / (m.gravity * std::max(n, 1));
    };
    for (int k = 0; k < f.stance1_force_nodes; ++k) {
      const int q = f.starts_in_swing ? k + 1 : k;
      const double t = f.t_start + q * st1 / P;
      const Vec3 fv = forceAt(t);
      for (int d = 0; d < 3; ++d) b[foot_var::kForces + 6 * k + d] = fv[d];
    }
    for (int k = 0; k < f.stance2_force_nodes; ++k) {
      const double t = t_td[i] + (k + 1) * st2 / P;
      const Vec3 fv = forceAt(t);
      for (int d = 0; d < 3; ++d) b[foot_var::kForces + 6 * (f.stance1_force_nodes + k) + d] = fv[d];
    }
  }
  return x;
}

}  // namespace stride::init
