#include <stride/planner/task.hpp>

#include <cmath>

namespace stride::planner {

Task standingTask(const PlannerModel& model, terrain::TerrainPtr terrain, double x, double y, double yaw,
                  double time_in_stance) {
  Task t;
  t.terrain = std::move(terrain);
  const double c = std::cos(yaw), s = std::sin(yaw);
  double mean_ground = 0.0;
  for (int i = 0; i < kNumFeet; ++i) {
    const Vec3& n = model.nominal_foot[i];
    const double fx = x + c * n.x() - s * n.y(), fy = y + s * n.x() + c * n.y();
    const double h = t.terrain->height(fx, fy);
    mean_ground += h / kNumFeet;
    t.feet[i].position = Vec3(fx, fy, h + model.foot_radius);
    t.feet[i].phase = FootPhase::kStance;
    t.feet[i].time_in_phase = time_in_stance;
  }
  t.start.position = Vec3(x, y, mean_ground + model.nominal_height);
  t.start.euler = Vec3(0.0, 0.0, yaw);
  t.goal.x = x;
  t.goal.y = y;
  t.goal.yaw = yaw;
  return t;
}

}  // namespace stride::planner
