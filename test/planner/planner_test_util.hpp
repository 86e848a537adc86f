#pragma once
// Shared by the planner and init tests: the robot's planner model and the benchmark task files.

#include <stride/init/naive_guess.hpp>
#include <stride/planner/problem.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/tools/task_file.hpp>

#include <string>
#include <vector>

namespace stride::test {

inline const planner::PlannerModel& robotModel() {
  static const planner::PlannerModel m =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  return m;
}

inline std::string casePath(const std::string& name) {
  return std::string(STRIDE_SOURCE_DIR) + "/tools/bench/cases/" + name + ".yaml";
}

inline const std::vector<std::string>& caseNames() {
  static const std::vector<std::string> n = {"trot_1.2s_flat",     "trot_1.0s_flat",     "walk_3.0s_flat",
                                             "trot_2.4s_step_0.2m", "trot_midswing_flat", "trot_step_up_box"};
  return n;
}

inline tools::TaskFile loadCase(const std::string& name) { return tools::loadTaskFile(casePath(name), robotModel()); }

}  // namespace stride::test
