#include <stride/planner/robot_model.hpp>

namespace stride::planner {

PlannerModel makePlannerModel(const robot::RobotDescription& robot) {
  const robot::SrbdParameters& s = robot.srbd();
  PlannerModel m;
  m.mass = s.mass;
  m.inertia_base = s.inertia_base;
  m.com_base = s.com_base;
  m.foot_radius = robot.footRadius();
  // CoM height above the terrain at the nominal stance: the base origin height plus the CoM's z.
  m.nominal_height = s.nominal_base_height + s.com_base.z();
  for (int i = 0; i < kNumFeet; ++i) {
    m.nominal_foot[i] = s.nominal_foot_base[i] - s.com_base;
    const robot::LegGeometry& g = robot.leg(i);
    const double leg_length = g.kfe_offset.norm() + g.foot_offset.norm();
    // Sized so the stance foot of a trot stepping ~0.3 m stays inside, and the knee keeps a
    // margin from full stretch: fractions of the thigh + shank length.
    m.range_of_motion[i].scaling = Vec3(0.40 * leg_length, 0.22 * leg_length, 0.28 * leg_length);
    m.range_of_motion[i].exponent = Vec3(4.0, 4.0, 4.0);
    m.hip[i] = g.haa_origin + g.hfe_offset - s.com_base;
    m.leg_length[i] = leg_length;
  }
  m.friction = 0.6;
  m.max_normal_force = 2.0 * m.mass * m.gravity;
  return m;
}

}  // namespace stride::planner
