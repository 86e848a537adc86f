#include <stride/lmtr_tools/expert.hpp>

#include <stride/init/naive_guess.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace stride::lmtr_tools {

using lmtr::Pose2;
using lmtr::TerrainFeature;

namespace {

// Uniform in [lo, hi) from 53 random bits (the same on every standard library).
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Quintic step over u in [-1, 1]: 0 below, 1 above, C2; value and first two derivatives in u.
void quinticStep(double u, double* s, double* ds, double* dds) {
  if (u <= -1.0) {
    *s = 0.0, *ds = 0.0, *dds = 0.0;
    return;
  }
  if (u >= 1.0) {
    *s = 1.0, *ds = 0.0, *dds = 0.0;
    return;
  }
  const double t = 0.5 * (u + 1.0);
  *s = t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
  *ds = 0.5 * 30.0 * t * t * (1.0 - t) * (1.0 - t);
  *dds = 0.25 * 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t);
}

constexpr double kTrotCycle = 0.6;   // s: (1 - cycle_factor) * 1.2 s
constexpr double kApproachTime = 1.0;  // s: lateral and yaw offsets decay with this time constant
constexpr double kRampTime = 0.4;    // s: the speed ramps up from standing with this time constant

}  // namespace

StepTerrain::StepTerrain(std::vector<TerrainFeature> edges, double edge_width, double cost_width, double cost_weight)
    : edges_(std::move(edges)), width_(edge_width), cost_width_(cost_width), cost_weight_(cost_weight) {}

terrain::HeightSample StepTerrain::eval(double x, double y, double width) const {
  terrain::HeightSample out;
  for (const TerrainFeature& e : edges_) {
    const Eigen::Vector2d n(std::cos(e.yaw), std::sin(e.yaw));
    const double u = (n.x() * (x - e.x) + n.y() * (y - e.y)) / width;
    double s, ds, dds;
    quinticStep(u, &s, &ds, &dds);
    out.height += e.height_change * s;
    out.gradient += e.height_change * ds / width * n;
    out.hessian += e.height_change * dds / (width * width) * n * n.transpose();
  }
  return out;
}

double StepTerrain::height(double x, double y) const { return eval(x, y, width_).height; }
Eigen::Vector2d StepTerrain::heightGradient(double x, double y) const { return eval(x, y, width_).gradient; }
Eigen::Matrix2d StepTerrain::heightHessian(double x, double y) const { return eval(x, y, width_).hessian; }
double StepTerrain::footholdCost(double x, double y) const {
  return cost_weight_ * eval(x, y, cost_width_).gradient.squaredNorm();
}
Eigen::Vector2d StepTerrain::footholdCostGradient(double x, double y) const {
  const terrain::HeightSample s = eval(x, y, cost_width_);
  return 2.0 * cost_weight_ * s.hessian * s.gradient;
}
std::string StepTerrain::describe() const {
  std::ostringstream ss;
  ss << "StepTerrain(" << edges_.size() << " edges)";
  return ss.str();
}

Pose2 ShTask::intendedPose(double t) const {
  const double decay = std::exp(-t / kApproachTime);
  return Pose2{speed * (t - kRampTime * (1.0 - std::exp(-t / kRampTime))), y0 * decay, yaw0 * decay};
}

ShTask sampleShTask(const ExpertOptions& o, std::int64_t index) {
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(index) * 0xD1B54A32D192ED03ull);
  ShTask sh;
  sh.index = index;
  sh.y0 = uniform(rng, -o.lateral_max, o.lateral_max);
  sh.yaw0 = uniform(rng, -o.yaw_max_deg, o.yaw_max_deg) * M_PI / 180.0;
  sh.speed = uniform(rng, o.speed_min, o.speed_max);
  sh.diagonal = uniform(rng, 0.0, 1.0) < 0.5 ? 0 : 1;
  if (o.kind == lmtr::TaskKind::kTerrain) {
    double x = uniform(rng, 0.55, 0.9);
    while (x < 4.0) {
      TerrainFeature e;
      e.x = x;
      e.y = 0.0;
      e.height_change = uniform(rng, -0.16, 0.16);
      e.yaw = uniform(rng, -15.0, 15.0) * M_PI / 180.0;
      sh.edges.push_back(e);
      x += uniform(rng, 0.25, 1.0);
    }
    sh.terrain = std::make_shared<StepTerrain>(sh.edges);
  } else {
    sh.terrain = std::make_shared<terrain::FlatTerrain>(0.0);
  }
  return sh;
}

planner::GaitTiming clockGait(const ShTask& sh, const planner::Task& task, double t0, const planner::PlannerParams& params) {
  planner::GaitTiming g = task.gait;
  g.duty_factor = 0.5;
  g.cycle_factor = 0.5;
  const double first_a = sh.diagonal == 0 ? 0.15 : 0.45, first_b = sh.diagonal == 0 ? 0.45 : 0.15;
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootState& f = task.feet[static_cast<std::size_t>(i)];
    const double phase = (i == 0 || i == 3) ? first_a : first_b;  // LF, RH | RF, LH
    double earliest = t0 + params.lift_off_margin + 0.03;
    if (f.phase == planner::FootPhase::kSwing) earliest = t0 + (f.swing_duration - f.time_in_phase) + params.min_stance;
    const double next = phase + std::ceil((earliest - phase) / kTrotCycle) * kTrotCycle;
    g.offsets[static_cast<std::size_t>(i)] = std::clamp((next - t0) / task.horizon, 0.0, 0.99);
  }
  return g;
}

std::vector<TerrainFeature> featuresAhead(const std::vector<TerrainFeature>& edges, const planner::Task& task) {
  const double c = std::cos(task.start.euler[2]), s = std::sin(task.start.euler[2]);
  std::vector<std::pair<double, TerrainFeature>> ahead;
  for (const TerrainFeature& e : edges) {
    // The point of the edge line nearest the CoM's line of sight (the heading ray).
    const Eigen::Vector2d n(std::cos(e.yaw), std::sin(e.yaw)), d(c, s);
    const Eigen::Vector2d r(task.start.position.x(), task.start.position.y()), q(e.x, e.y);
    const double dn = n.dot(d);
    if (std::abs(dn) < 1e-6) continue;
    const double along = n.dot(q - r) / dn;
    if (along < -0.3) continue;  // behind the robot (a little behind still matters to the hind feet)
    TerrainFeature f = e;
    f.x = r.x() + along * d.x();
    f.y = r.y() + along * d.y();
    ahead.emplace_back(along, f);
  }
  std::sort(ahead.begin(), ahead.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<TerrainFeature> out;
  for (std::size_t k = 0; k < ahead.size() && k < static_cast<std::size_t>(lmtr::kNumFeatures); ++k)
    out.push_back(ahead[k].second);
  return out;
}

planner::Task initialTask(const planner::PlannerModel& model, const ShTask& sh) {
  planner::Task t = planner::standingTask(model, sh.terrain, 0.0, sh.y0, sh.yaw0, 0.0);
  t.horizon = lmtr::kSegmentHorizon;
  return t;
}

ExpertSegment segmentTask(const ShTask& sh, planner::Task state, double t0, const ExpertOptions& o,
                          const planner::PlannerParams& params) {
  ExpertSegment seg;
  seg.t0 = t0;
  const Pose2 end = sh.intendedPose(t0 + state.horizon);
  state.goal.x = end.x;
  state.goal.y = end.y;
  state.goal.yaw = end.yaw;
  state.goal.stop = false;
  state.gait = clockGait(sh, state, t0, params);
  seg.task = state;
  seg.gamma = sh.intendedPose(t0 + o.gamma_lead);
  seg.features = featuresAhead(sh.edges, state);
  return seg;
}

std::vector<ExpertSegment> solveExpert(const planner::PlannerModel& model, const planner::PlannerParams& params,
                                       const ShTask& sh, const ExpertOptions& o) {
  std::vector<ExpertSegment> out;
  planner::Task state = initialTask(model, sh);
  planner::SolverOptions so;
  so.max_iterations = o.max_iterations;
  so.exact_hessian = o.exact_hessian;
  for (int k = 0; k < o.segments; ++k) {
    ExpertSegment seg = segmentTask(sh, state, k * o.replan_period, o, params);
    try {
      planner::TrajectoryProblem problem(model, params, seg.task);
      seg.result = planner::solve(problem, init::naiveGuess(problem), so);
    } catch (const std::invalid_argument&) {
      break;  // a state the formulation cannot take (e.g. a swing landing too late): end the chain
    }
    if (!seg.result.stats.converged) break;
    state = lmtr::shiftedTask(seg.result.solution, o.replan_period, seg.task);
    out.push_back(std::move(seg));
  }
  return out;
}

std::vector<std::string> expertMetaFields() { return {"task_id", "segment", "t0", "iterations", "final_inf_pr"}; }

void appendRecords(const ShTask& sh, const std::vector<ExpertSegment>& segments, lmtr::TaskKind kind,
                   std::vector<double>* records) {
  Eigen::VectorXd x(lmtr::xDim(kind)), tau(lmtr::kTauDim);
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const ExpertSegment& s = segments[k];
    lmtr::encodeTask(s.task, s.gamma, s.features, kind, x);
    lmtr::encodeSegment(s.result.solution, lmtr::RelativeFrame::ofTask(s.task), tau);
    records->push_back(static_cast<double>(sh.index));
    records->push_back(static_cast<double>(k));
    records->push_back(s.t0);
    records->push_back(s.result.stats.iterations);
    records->push_back(s.result.stats.final_inf_pr);
    records->insert(records->end(), x.data(), x.data() + x.size());
    records->insert(records->end(), tau.data(), tau.data() + tau.size());
  }
}

}  // namespace stride::lmtr_tools
