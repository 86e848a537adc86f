// Gait presets of the walking stack (rates, horizons, contact timing, goal speed, iteration caps).
#include "stride/runtime/walking.hpp"

#include <cmath>
#include <stdexcept>

namespace stride::runtime {

GaitPreset gaitPreset(scenario::Gait gait, double rate_hz) {
  GaitPreset p;
  if (gait == scenario::Gait::Walk) {
    // One foot at a time: duty 0.75 over a cycle that fits a stance-swing-stance in 3 s.
    p.rate_hz = 1.0;
    p.gait.horizon = 3.0;
    p.gait.timing.duty_factor = 0.75;
    p.gait.timing.cycle_factor = 0.6;  // cycle = 1.2 s, swing 0.3 s
    p.gait.timing.offsets = {0.05, 0.25, 0.15, 0.35};  // LF, RF, LH, RH lift-offs spread over a cycle
    // One step per foot per horizon: a 0.3 m step (the paper's walk) every 3 s.
    p.max_speed_mps = 0.1;
    p.max_iterations = 30;
    // Refreshes to the last iteration: with the trot's 70% cut-off the walk down the 0.20 m step
    // fell at 6.6 s (lockstep; with none: reached, 4 of 187 fallbacks).
    p.refresh_budget_fraction = 1.0;
    // Measured in lockstep on step_down_0.20 (true terrain): at 40 m/s^2 the walk reaches its goal
    // without a body contact; at 60 and 80 a shank touches the edge. The trot keeps the planner's
    // 60: at 40 on the perceived map (where the rows are active, its noise > 1 cm) the real-time
    // WBC missed 0.7-4% of its ticks in four runs, at 60 0.02-0.05% in two 20 s runs (later 60 s
    // runs: 0.24-1.4%, in bursts, so not the only cause).
    p.swing_max_vertical_acceleration = 40.0;
    // The base-height reference runs in a line from the start's terrain to the goal's; at 10 it
    // held the base low while the front feet stood on the 0.20 m step, the front knees folded
    // back onto the edge (step_up_0.20 perceiving: LF shank at 12.1 s). Measured at 0.1 (with
    // the shank rows): the perceiving walk up and down reach their goals, the true-terrain walk
    // down from 4 starts 3 of 4, up 1 of 4 (at 10: 4 of 4 and 0 of 4, the perceiving walks fail).
    p.w_base_height = 0.1;
    // The perceived 0.20 m step (lockstep, stride_sil step_down_0.20 / step_up_0.20 --gait walk):
    // with these the walk down reached its goal in 4 of 5 runs (before: fell at 13.7 s, hind
    // feet on the perceived edge, which lay 6-8 cm past the true one). The trot keeps the
    // defaults: with these its run on step_up_0.20 fell at 4.1-4.8 s (without them after 6 s),
    // and it falls on the step either way.
    p.map_shadow_fill_radius_m = 0.10;
    p.foothold_slope_sigma_m = 0.025;
    p.foothold_slope_power = 2.0;
    p.foothold_riser_cost_weight = 100.0;
    // Stair-step courses (the paper's distribution, seeds 1-10, 3 m, stride_sil --gait walk,
    // lockstep, perceiving): with all of these 8 of 10 reach the goal, 7 with every foothold at
    // least 3 cm from an edge (seed 4: 2.8 cm executed; 5 and 10 fall, hind shanks on risers).
    // Without any: 0 of 6 (seeds 1-6); hind landings off risers + the shank rows' knee at 45 deg:
    // 3 of 6; + keep-outs 5 cm: 5 of 10; + moving steps in place over the edge ahead: 5 of 10
    // (other seeds); + risers on the knee's side kept 0.92 x rise + 2 cm away: the 8 of 10. The
    // perceiving walk up / down the 0.20 m step: goal at 28.14 / 20.80 s (without: 23.8 / 23.7).
    p.hind_step_clearance = true;
    p.planner_params = {{"shank_knee_offset_xy", 0.22},   {"shank_knee_offset_z", 0.24},
                        {"foothold_keep_out", 0.05},      {"foothold_keep_out_cross", 0.03},
                        {"foothold_keep_out_riser", 0.92}};
  } else {
    // Trot: diagonal pairs (LF+RH, RF+LH) half a cycle apart, 0.3 s swings.
    p.rate_hz = 10.0;
    p.gait.horizon = 1.2;
    p.gait.timing.duty_factor = 0.5;
    p.gait.timing.cycle_factor = 0.5;  // cycle 0.6 s
    p.gait.timing.offsets = {0.02, 0.27, 0.27, 0.02};
    // Measured with stride_sil on flat_goal_3m (lockstep): 20 iterations and 0.35 m/s reach the
    // 3 m goal at 0.34 m/s with 2 of 135 cycles falling back (solve p50 75 ms, p99 172 ms);
    // 10 iterations fall (most refinements rejected), so do 0.45 m/s.
    p.max_speed_mps = 0.35;
    p.max_iterations = 20;
    // N = 10 (the 10 Hz, 1.2 s target): a truncated solve cannot make durations that moved far
    // feasible again. flat_goal_3m --max-iter 10, lockstep, cycles falling back at a window of
    // 0.15 / 0.12 / 0.10 / 0.08 s: fell / 1 of 75 / 2 of 77 / 0 of 78 (session 5); with the
    // friction diamond 2 of 81 at 0.15, 0 of 74 at 0.08.
    p.few_iterations = 10;
    // Lockstep, perceiving, step_up_0.20: without it the trot fell at 5.57 s (LH shank on the
    // riser's corner, LH landing planned 5.9 cm before it); with it the goal at 10.31 s.
    p.hind_step_clearance = gait == scenario::Gait::Trot;
  }
  if (gait == scenario::Gait::Lmtr) {
    // LMTR (paper Sec. IV-B.b: 1.2 s horizons replanned at 2-3.3 Hz, 0.7 m/s). The model's tau is
    // the 1.2 s segment. Timing of the expert data: swings at the 0.2 s minimum, stances about
    // 0.6 s (a 0.8 s cycle, duty 0.75); mpc::nextTask continues lift-offs with this stance time.
    // Measured with stride_lmtr_replay (nominal tracking): 2.5 Hz with 30 iterations keeps plans
    // accepted where 5 Hz with 10 fails most cycles (30 x ~8 ms fits the 0.4 s period).
    p.rate_hz = 2.5;
    p.gait.horizon = 1.2;
    p.gait.timing.duty_factor = 0.75;
    p.gait.timing.cycle_factor = 1.0 / 3.0;
    p.max_speed_mps = 0.7;
    p.max_iterations = 30;
    // The base 8 cm below the nominal standing height. At the nominal height the LMTR trot's legs
    // went near straight from 0.4 m/s (the WBC's knee guard active 490 ticks before a fall at
    // 5.6 s on flat_lmtr_4m; the heuristic trot: 0), a stance foot lifted and the next slipped.
    // Measured with stride_sil flat_lmtr_4m --no-depth, sensor seeds 1/2/3: falls at 5.57/5.59/
    // 6.74 s after 1.32/1.24/1.71 m at offset 0; at -0.08 seed 1 reaches the goal at 10.1 s
    // (0.84 m/s over 0.4 s, knee guard 22 ticks), seeds 2/3 fall at 8.96/8.76 s after 3.14/3.39 m.
    // -0.03..-0.07 fell at 6.6-9.8 s, -0.10 at 5.6 s. With the WBC's friction diamond (session 7,
    // main): 9 of 10 seeds reach the goal at 10.3-11.0 s, 0.85-0.96 m/s peak; seed 3 falls at 9.47 s.
    p.base_height_offset_m = -0.08;
    // Feet within 0.85 leg lengths of their hips. Without it the v2 model (11520 pairs) planned a
    // hind touchdown ~0.27 m ahead of its nominal place; that foot slid 0.2 m in stance and the
    // robot fell. stride_sil flat_lmtr_4m --no-depth, noise seeds 1-10 (session 15): v2 3 of 10
    // reach without, 6 of 10 at 0.9, 10 of 10 at 0.85 (9.5-10.2 s, peak 0.95-1.05 m/s, no
    // cycle falling back); v1 9 of 10 without, 10 of 10 at 0.85 (10.1-10.8 s).
    p.planner_params = {{"leg_reach", 0.85}};
  }
  if (rate_hz > 0.0) p.rate_hz = rate_hz;
  return p;
}

void setMapParam(GaitPreset& preset, const std::string& name, double value) {
  if (!std::isfinite(value) || value < 0.0) throw std::invalid_argument("map parameter " + name + ": must be finite and >= 0");
  if (name == "shadow_fill_radius_m") preset.map_shadow_fill_radius_m = value;
  else if (name == "slope_sigma_m") preset.foothold_slope_sigma_m = value;
  else if (name == "slope_power") preset.foothold_slope_power = value;
  else if (name == "slope_weight") preset.foothold_slope_weight = value;
  else if (name == "riser_cost_weight") preset.foothold_riser_cost_weight = value;
  else if (name == "riser_cost_falloff") preset.foothold_riser_cost_falloff = value;
  else if (name == "hind_riser_margin_m") preset.hind_riser_margin_m = value;
  else if (name == "hind_edge_margin_m") preset.hind_edge_margin_m = value;
  else if (name == "range_of_motion_raise_m") preset.range_of_motion_raise_m = value;
  else if (name == "clock_lift_offs") {
    if (value != 0.0 && value != 1.0) throw std::invalid_argument("map parameter clock_lift_offs: 0 or 1");
    preset.gait.clock_lift_offs = value == 1.0;
  }
  else if (name == "hind_step_clearance") {
    if (value != 0.0 && value != 1.0) throw std::invalid_argument("map parameter hind_step_clearance: 0 or 1");
    preset.hind_step_clearance = value == 1.0;
  }
  else throw std::invalid_argument("unknown map parameter: " + name);
}

}  // namespace stride::runtime
