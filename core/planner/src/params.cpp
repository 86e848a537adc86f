// Planner parameters set by name (tools' --param, the onboard's --planner-param).
#include "stride/planner/model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace stride::planner {

void setParam(PlannerParams& p, const std::string& name, double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("planner parameter " + name + ": not a finite number");
  struct Field {
    const char* name;
    double* ptr;
  };
  const Field fields[] = {{"dt_base_poly", &p.dt_base_poly}, {"dt_dynamics", &p.dt_dynamics},
                          {"dt_range_of_motion", &p.dt_range_of_motion}, {"min_stance", &p.min_stance},
                          {"max_stance", &p.max_stance}, {"min_swing", &p.min_swing}, {"max_swing", &p.max_swing},
                          {"duration_window", &p.duration_window}, {"apex_clearance", &p.apex_clearance},
                          {"swing_clearance", &p.swing_clearance}, {"swing_path_margin", &p.swing_path_margin},
                          {"swing_path_activation", &p.swing_path_activation}, {"shank_knee_offset_xy", &p.shank_knee_offset_xy},
                          {"shank_knee_offset_z", &p.shank_knee_offset_z}, {"shank_radius", &p.shank_radius},
                          {"swing_path_max_vertical_acceleration", &p.swing_path_max_vertical_acceleration}, {"max_touchdown_speed", &p.max_touchdown_speed},
                          {"w_force", &p.w_force}, {"w_force_rate", &p.w_force_rate},
                          {"w_base_angular_rate", &p.w_base_angular_rate},
                          {"w_base_linear_rate", &p.w_base_linear_rate}, {"w_foothold", &p.w_foothold},
                          {"w_base_height", &p.w_base_height}, {"w_base_attitude", &p.w_base_attitude},
                          {"w_foothold_nominal", &p.w_foothold_nominal}, {"lift_off_margin", &p.lift_off_margin},
                          {"max_apex_height", &p.max_apex_height}, {"max_pitch_roll", &p.max_pitch_roll},
                          {"leg_reach", &p.leg_reach}, {"foothold_keep_out", &p.foothold_keep_out},
                          {"foothold_keep_out_riser", &p.foothold_keep_out_riser},
                          {"foothold_keep_out_cross", &p.foothold_keep_out_cross}};
  if (name == "shank_rows") {
    if (v != 0.0 && v != 1.0) throw std::invalid_argument("planner parameter shank_rows: 0 or 1, not " + std::to_string(v));
    p.shank_rows = v == 1.0;
    return;
  }
  for (const auto& f : fields)
    if (name == f.name) {
      *f.ptr = v;
      return;
    }
  throw std::invalid_argument("unknown planner parameter: " + name);
}

}  // namespace stride::planner
