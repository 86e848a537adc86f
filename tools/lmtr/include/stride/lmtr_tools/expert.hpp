#pragma once
// Expert data for LMTR (paper Sec. III-C 2, Fig. 5) on this planner.
//
// Stationary-horizon (SH) task: the robot stands at a random lateral offset and yaw from a line
// of travel (the world x axis) and is to walk along it at a random speed; terrain tasks add
// stair-step edges across the line (0.25-1 m apart, -0.16..0.16 m high, yawed -15..15 deg).
// The planner's problem has one stance-swing-stance per foot, so a long expert trajectory is made
// as a chain of 1.2 s segments, each solved from the naive guess with a high iteration cap, the
// next starting from the previous one's state after one replanning period (tracked exactly):
// each segment is one receding-horizon pair {x, tau}. The segment's end pose follows the SH
// task's intended path (a smooth approach to the line at the task's speed), its contact timing a
// trot clock whose diagonal order is drawn per task (a mode x alone does not determine at a
// standstill), and gamma in x is the intended pose gamma_lead seconds after the segment start.

#include <stride/lmtr/segment.hpp>
#include <stride/planner/solver.hpp>
#include <stride/terrain/terrain.hpp>

#include <cstdint>
#include <vector>

namespace stride::lmtr_tools {

struct ExpertOptions {
  lmtr::TaskKind kind = lmtr::TaskKind::kFlat;
  std::uint64_t seed = 1;
  int segments = 4;             // solves per SH task
  double replan_period = 0.4;   // s between segment starts (2.5 Hz)
  double gamma_lead = 1.6;      // s: gamma is the intended pose this long after a segment's start
  int max_iterations = 300;     // the expert's iteration cap
  // Ipopt's exact Hessian for the experts (the Fig. 7 refinement's solver) instead of the
  // limited-memory quasi-Newton the MPC uses.
  bool exact_hessian = false;
  double lateral_max = 0.25;    // m, |y0|
  double yaw_max_deg = 25.0;    // |yaw0|
  double speed_min = 0.2, speed_max = 0.5;  // m/s along the line
};

// A stair-step terrain: h(p) = sum_i dh_i * S(n_i . (p - q_i) / w), S a C2 quintic step, plus a
// foothold cost w_c |grad h_wide|^2 (h_wide: the same edges smoothed over cost_width).
class StepTerrain final : public terrain::Terrain {
 public:
  StepTerrain(std::vector<lmtr::TerrainFeature> edges, double edge_width = 0.02, double cost_width = 0.10,
              double cost_weight = 1.0);
  double height(double x, double y) const override;
  Eigen::Vector2d heightGradient(double x, double y) const override;
  Eigen::Matrix2d heightHessian(double x, double y) const override;
  double footholdCost(double x, double y) const override;
  Eigen::Vector2d footholdCostGradient(double x, double y) const override;
  std::string describe() const override;
  const std::vector<lmtr::TerrainFeature>& edges() const { return edges_; }

 private:
  terrain::HeightSample eval(double x, double y, double width) const;
  std::vector<lmtr::TerrainFeature> edges_;
  double width_, cost_width_, cost_weight_;
};

struct ShTask {
  std::int64_t index = 0;
  double y0 = 0.0, yaw0 = 0.0, speed = 0.3;
  int diagonal = 0;                       // 0: LF+RH step first, 1: RF+LH first
  std::vector<lmtr::TerrainFeature> edges;  // world, along +x (terrain tasks)
  terrain::TerrainPtr terrain;
  lmtr::Pose2 intendedPose(double t) const;  // the path the SH task asks for
};

ShTask sampleShTask(const ExpertOptions& options, std::int64_t index);

// The trot clock's gait for a segment that starts at global time t0 from `task`'s feet.
planner::GaitTiming clockGait(const ShTask& sh, const planner::Task& task, double t0, const planner::PlannerParams& params);

// The two nearest edges ahead of the task's CoM (along its heading), nearest first.
std::vector<lmtr::TerrainFeature> featuresAhead(const std::vector<lmtr::TerrainFeature>& edges, const planner::Task& task);

struct ExpertSegment {
  double t0 = 0.0;              // global time of the segment start
  planner::Task task;           // with the goal and gait the expert was given
  lmtr::Pose2 gamma;
  std::vector<lmtr::TerrainFeature> features;
  planner::SolveResult result;
};

// The first standing task of an SH task.
planner::Task initialTask(const planner::PlannerModel& model, const ShTask& sh);
// The segment task at global time t0 from a state task: goal = intended pose at t0 + horizon,
// gait = the trot clock's, and gamma/features for x.
ExpertSegment segmentTask(const ShTask& sh, planner::Task state, double t0, const ExpertOptions& options,
                          const planner::PlannerParams& params);

// Solves the chain; stops at the first segment that does not converge (later ones would start
// from it). Returns the converged segments.
std::vector<ExpertSegment> solveExpert(const planner::PlannerModel& model, const planner::PlannerParams& params,
                                       const ShTask& sh, const ExpertOptions& options);

// Dataset records of converged segments: meta [task_id, segment, t0, iterations, final_inf_pr], x, tau.
std::vector<std::string> expertMetaFields();
void appendRecords(const ShTask& sh, const std::vector<ExpertSegment>& segments, lmtr::TaskKind kind,
                   std::vector<double>* records);

}  // namespace stride::lmtr_tools
