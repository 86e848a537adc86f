// The gait presets' map fields set by name (stride_onboard --map-param) and the trot's hind
// landing clearance.
#include <stride/runtime/walking.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

using namespace stride;

TEST(GaitPresets, SetMapParamSetsTheNamedFieldAndRefusesBadInput) {
  runtime::GaitPreset p = runtime::gaitPreset(scenario::Gait::Trot, 0.0);
  runtime::setMapParam(p, "shadow_fill_radius_m", 0.1);
  runtime::setMapParam(p, "slope_sigma_m", 0.025);
  runtime::setMapParam(p, "slope_power", 2.0);
  runtime::setMapParam(p, "riser_cost_weight", 30.0);
  runtime::setMapParam(p, "riser_cost_falloff", 1.5);
  EXPECT_DOUBLE_EQ(p.map_shadow_fill_radius_m, 0.1);
  EXPECT_DOUBLE_EQ(p.foothold_slope_sigma_m, 0.025);
  EXPECT_DOUBLE_EQ(p.foothold_slope_power, 2.0);
  EXPECT_DOUBLE_EQ(p.foothold_riser_cost_weight, 30.0);
  EXPECT_DOUBLE_EQ(p.foothold_riser_cost_falloff, 1.5);
  runtime::setMapParam(p, "hind_riser_margin_m", 0.16);
  runtime::setMapParam(p, "hind_edge_margin_m", 0.08);
  EXPECT_DOUBLE_EQ(p.hind_riser_margin_m, 0.16);
  EXPECT_DOUBLE_EQ(p.hind_edge_margin_m, 0.08);
  EXPECT_DOUBLE_EQ(p.range_of_motion_raise_m, 0.0) << "off unless asked for";
  runtime::setMapParam(p, "range_of_motion_raise_m", 0.07);
  EXPECT_DOUBLE_EQ(p.range_of_motion_raise_m, 0.07);
  runtime::setMapParam(p, "clock_lift_offs", 0.0);
  EXPECT_FALSE(p.gait.clock_lift_offs);
  runtime::setMapParam(p, "clock_lift_offs", 1.0);
  EXPECT_TRUE(p.gait.clock_lift_offs);
  EXPECT_THROW(runtime::setMapParam(p, "clock_lift_offs", 0.5), std::invalid_argument);
  runtime::setMapParam(p, "slope_weight", 3.0);
  EXPECT_DOUBLE_EQ(p.foothold_slope_weight, 3.0);
  runtime::setMapParam(p, "hind_step_clearance", 0.0);
  EXPECT_FALSE(p.hind_step_clearance);
  runtime::setMapParam(p, "hind_step_clearance", 1.0);
  EXPECT_TRUE(p.hind_step_clearance);
  EXPECT_THROW(runtime::setMapParam(p, "hind_step_clearance", 0.5), std::invalid_argument);
  EXPECT_TRUE(p.hind_step_clearance) << "a refused value leaves the flag as it was";
  EXPECT_THROW(runtime::setMapParam(p, "riser_cost", 1.0), std::invalid_argument);
  EXPECT_THROW(runtime::setMapParam(p, "slope_power", -1.0), std::invalid_argument);
  EXPECT_THROW(runtime::setMapParam(p, "slope_power", std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_DOUBLE_EQ(p.foothold_slope_power, 2.0) << "a refused value leaves the field as it was";
}

TEST(GaitPresets, TheTrotAndTheWalkMoveHindLandingsOffSteps) {
  EXPECT_TRUE(runtime::gaitPreset(scenario::Gait::Trot, 0.0).hind_step_clearance);
  EXPECT_TRUE(runtime::gaitPreset(scenario::Gait::Walk, 0.0).hind_step_clearance);
  EXPECT_FALSE(runtime::gaitPreset(scenario::Gait::Lmtr, 0.0).hind_step_clearance);
}

// The walk's planner settings for steps (its keep-outs, their crossing and riser margins, the
// shank rows' knee) are valid planner parameters; the trot and LMTR set none.
TEST(GaitPresets, TheWalkKeepsFootholdsOffEdgesWithValidPlannerSettings) {
  const runtime::GaitPreset walk = runtime::gaitPreset(scenario::Gait::Walk, 0.0);
  planner::PlannerParams p;
  for (const auto& [name, value] : walk.planner_params) planner::setParam(p, name, value);
  EXPECT_NO_THROW(p.validate());
  EXPECT_DOUBLE_EQ(p.foothold_keep_out, 0.05);
  EXPECT_DOUBLE_EQ(p.foothold_keep_out_cross, 0.03);
  EXPECT_DOUBLE_EQ(p.foothold_keep_out_riser, 0.92);
  EXPECT_DOUBLE_EQ(p.shank_knee_offset_xy, 0.22);
  EXPECT_DOUBLE_EQ(p.shank_knee_offset_z, 0.24);
  EXPECT_TRUE(runtime::gaitPreset(scenario::Gait::Trot, 0.0).planner_params.empty());
  // The LMTR trot keeps its feet within 0.85 leg lengths of the hips (the v2 model's far-forward
  // hind touchdowns slid and fell without it).
  const runtime::GaitPreset lmtr = runtime::gaitPreset(scenario::Gait::Lmtr, 0.0);
  planner::PlannerParams q;
  for (const auto& [name, value] : lmtr.planner_params) planner::setParam(q, name, value);
  EXPECT_NO_THROW(q.validate());
  EXPECT_EQ(lmtr.planner_params.size(), 1u);
  EXPECT_DOUBLE_EQ(q.leg_reach, 0.85);
}
