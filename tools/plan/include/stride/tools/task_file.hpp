#pragma once
// Planning tasks from YAML or JSON files (JSON is read as YAML). Every key is checked: an unknown
// key or a bad value throws std::invalid_argument naming the key and the file.
//
//   name: trot_1.2s_flat
//   horizon_s: 1.2
//   max_iterations: 100
//   start: {x: 0, y: 0, yaw_deg: 0}      # standing at the nominal stance on the terrain
//   base: {position: [x,y,z], euler_deg: [r,p,y], linear_velocity: [..], angular_velocity: [..]}  # optional
//   feet:                                 # optional overrides per leg (LF RF LH RH)
//     LF: {phase: swing, time_in_phase: 0.15, swing_duration: 0.3, position: [..], velocity: [..],
//          touchdown_xy: [..]}
//   goal: {x: 0.4, y: 0, yaw_deg: 0, stop: true}
//   terrain: [{type: box, center: [..], size: [..], yaw_deg: 0}]   # ground z = 0 always
//   gait: {duty_factor: 0.5, cycle_factor: 0.5, offsets: [0.25, 0.5, 0.5, 0.25], swing_height: 0.08}

#include <stride/planner/task.hpp>

#include <string>

namespace stride::tools {

struct TaskFile {
  std::string name;
  planner::Task task;
  int max_iterations = 100;
};

TaskFile loadTaskFile(const std::string& path, const planner::PlannerModel& model);
TaskFile parseTask(const std::string& text, const planner::PlannerModel& model, const std::string& source = "<string>");

}  // namespace stride::tools
