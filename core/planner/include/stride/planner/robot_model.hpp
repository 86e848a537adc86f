#pragma once
// PlannerModel from the one robot description (link target stride_planner_robot).

#include <stride/planner/model.hpp>
#include <stride/robot/robot_description.hpp>

namespace stride::planner {

// Mass, inertia, CoM, nominal feet (relative to the CoM), nominal height and foot radius from the
// description; the range of motion is sized from each leg's thigh and shank lengths.
PlannerModel makePlannerModel(const robot::RobotDescription& robot);

}  // namespace stride::planner
