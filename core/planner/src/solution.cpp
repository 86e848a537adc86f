#include <stride/planner/solution.hpp>

#include <stride/planner/euler.hpp>

#include <algorithm>
#include <cmath>

namespace stride::planner {

Solution::Solution(std::shared_ptr<const ProblemLayout> layout, std::vector<double> variables)
    : layout_(std::move(layout)), x_(std::move(variables)) {
  if (!layout_ || static_cast<int>(x_.size()) != layout_->num_variables)
    throw std::invalid_argument("Solution: variable vector does not match the layout");
}

PlanSample Solution::sample(double t) const {
  const ProblemLayout& L = *layout_;
  t = std::clamp(t, 0.0, L.horizon);
  PlanSample s;
  s.t = t;
  spline::NodeSpline::Eval bl, ba;
  L.base_linear.evaluate(x_.data(), t, &bl);
  L.base_angular.evaluate(x_.data(), t, &ba);
  s.base_position = bl.pos;
  s.base_linear_velocity = bl.vel;
  s.base_linear_acceleration = bl.acc;
  s.base_euler = ba.pos;
  const Mat3 M = euler::rateMatrix<double>(ba.pos);
  s.base_angular_velocity = M * ba.vel;
  s.base_angular_acceleration = euler::rateMatrixDot<double>(ba.pos, ba.vel) * ba.vel + M * ba.acc;
  const double mg = L.model.mass * L.model.gravity;
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L.feet[i];
    const double* p = x_.data() + f.offset;
    if (f.starts_in_swing && t < f.t_start) {
      // The fixed swing still in flight: lands on the first stance foothold at rest.
      const Vec3 land(p[foot_var::kStance1Pos], p[foot_var::kStance1Pos + 1], p[foot_var::kStance1Pos + 2]);
      const spline::HermiteBasis b = spline::hermiteBasis(t, f.t_start);
      const Vec3 zero = Vec3::Zero();
      s.foot_position[i] = b.pos.apply<Vec3>(f.fixed_swing_p0, f.fixed_swing_v0, land, zero);
      s.foot_velocity[i] = b.vel.apply<Vec3>(f.fixed_swing_p0, f.fixed_swing_v0, land, zero);
      s.foot_acceleration[i] = b.acc.apply<Vec3>(f.fixed_swing_p0, f.fixed_swing_v0, land, zero);
      s.foot_force[i].setZero();
      s.contact[i] = false;
      continue;
    }
    spline::PhaseSpline::Eval me, fe;  // Jacobians stay empty: no allocation
    f.motion.evaluate(p, t, &me, false);
    f.force.evaluate(p, t, &fe, false);
    s.foot_position[i] = me.pos;
    s.foot_velocity[i] = me.vel;
    s.foot_acceleration[i] = me.acc;
    s.contact[i] = f.motion.phase(me.phase).contact;
    s.foot_force[i] = s.contact[i] ? Vec3(mg * fe.pos) : Vec3::Zero();
  }
  return s;
}

FootSchedule Solution::schedule(int foot) const {
  const FootLayout& f = layout_->feet[static_cast<size_t>(foot)];
  const double* p = x_.data() + f.offset;
  FootSchedule s;
  s.starts_in_swing = f.starts_in_swing;
  s.window_start = f.t_start;
  s.lift_off = f.t_start + p[foot_var::kStance1Duration];
  s.touchdown = s.lift_off + p[foot_var::kSwingDuration];
  s.stance1 = Vec3(p[foot_var::kStance1Pos], p[foot_var::kStance1Pos + 1], p[foot_var::kStance1Pos + 2]);
  s.stance2 = Vec3(p[foot_var::kStance2Pos], p[foot_var::kStance2Pos + 1], p[foot_var::kStance2Pos + 2]);
  return s;
}

PhysicsReport checkPhysics(const Solution& solution, double dt) {
  const ProblemLayout& L = solution.layout();
  const PlannerModel& m = L.model;
  PhysicsReport rep;
  const int n = static_cast<int>(std::ceil(L.horizon / dt - 1e-9));
  std::array<Vec3, kNumFeet> stance_anchor;
  std::array<int, kNumFeet> stance_id;
  stance_anchor.fill(Vec3::Zero());
  stance_id.fill(-1);
  double sum_l = 0.0, sum_a = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(k * dt, L.horizon);
    const PlanSample s = solution.sample(t);
    const Mat3 R = euler::rotation<double>(s.base_euler);
    const Mat3 Iw = R * m.inertia_base * R.transpose();
    Vec3 lin = m.mass * s.base_linear_acceleration + Vec3(0, 0, m.mass * m.gravity);
    Vec3 ang = Iw * s.base_angular_acceleration + s.base_angular_velocity.cross(Iw * s.base_angular_velocity);
    for (int i = 0; i < kNumFeet; ++i) {
      const Vec3& p = s.foot_position[i];
      const Vec3& f = s.foot_force[i];
      lin -= f;
      ang -= (p - s.base_position).cross(f);
      const double h = L.terrain->height(p.x(), p.y()) + m.foot_radius;
      if (s.contact[i]) {
        const Vec3 nrm = L.terrain->normal(p.x(), p.y());
        const double fn = nrm.dot(f);
        const double ft = (f - fn * nrm).norm();
        rep.max_friction_violation = std::max({rep.max_friction_violation, -fn, ft - m.friction * fn});
        rep.max_stance_height_error = std::max(rep.max_stance_height_error, std::abs(p.z() - h));
        // One stance = a run of contact samples; slip is the displacement from its first sample.
        if (stance_id[i] < 0) {
          stance_id[i] = 1;
          stance_anchor[i] = p;
        }
        rep.max_stance_slip = std::max(rep.max_stance_slip, (p - stance_anchor[i]).norm());
      } else {
        stance_id[i] = -1;
        rep.max_swing_force = std::max(rep.max_swing_force, f.norm());
        rep.max_swing_penetration = std::max(rep.max_swing_penetration, h - p.z());
      }
      const Vec3 u = R.transpose() * (p - s.base_position) - m.nominal_foot[i];
      if (s.contact[i] || !L.feet[i].starts_in_swing || t >= L.feet[i].t_start) {
        double c = 0.0;
        for (int d = 0; d < 3; ++d)
          c += std::pow(std::abs(u[d]) / m.range_of_motion[i].scaling[d], m.range_of_motion[i].exponent[d]);
        rep.max_range_of_motion = std::max(rep.max_range_of_motion, c);
      }
    }
    rep.max_linear_residual = std::max(rep.max_linear_residual, lin.norm());
    rep.max_angular_residual = std::max(rep.max_angular_residual, ang.norm());
    sum_l += lin.squaredNorm();
    sum_a += ang.squaredNorm();
    ++rep.samples;
  }
  rep.rms_linear_residual = std::sqrt(sum_l / rep.samples);
  rep.rms_angular_residual = std::sqrt(sum_a / rep.samples);
  rep.max_swing_penetration = std::max(0.0, rep.max_swing_penetration);
  return rep;
}

}  // namespace stride::planner
