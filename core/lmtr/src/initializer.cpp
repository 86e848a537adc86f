#include <stride/lmtr/initializer.hpp>

#include <stride/init/naive_guess.hpp>
#include <stride/planner/euler.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stride::lmtr {

namespace fv = planner::foot_var;
namespace bv = planner::base_var;

using Vec3 = Eigen::Vector3d;

std::vector<double> HeuristicInitializer::guess(const planner::TrajectoryProblem& problem) {
  return init::naiveGuess(problem);
}

LmtrInitializer::LmtrInitializer(std::shared_ptr<const LmtrModel> model, TaskKind kind)
    : model_(std::move(model)), kind_(kind), decoder_(model_), lookup_(model_) {
  model_->requireDims(xDim(kind), kTauDim, std::string("LMTR model for ") + taskKindName(kind) + " tasks");
  x_.setZero(model_->x_dim);
  z_.setZero(model_->z_dim);
  tau_.setZero(model_->tau_dim);
}

std::unique_ptr<LmtrInitializer> LmtrInitializer::fromFile(const std::string& path, TaskKind kind) {
  return std::make_unique<LmtrInitializer>(std::make_shared<const LmtrModel>(LmtrModel::load(path)), kind);
}

void LmtrInitializer::decodeX(const Eigen::Ref<const Eigen::VectorXd>& x) {
  x_ = x;
  lookup_result_ = lookup_.lookup(x_, z_);
  decoder_.decode(z_, x_, tau_);
}

planner::Goal LmtrInitializer::goalOfTau() const {
  return guess_options_.pin_final_state ? segmentFinalState(tau_, frame_) : segmentGoal(tau_, frame_);
}

planner::Task LmtrInitializer::prepare(const InitializerInput& input) {
  if (std::abs(input.task.horizon - kSegmentHorizon) > 1e-9)
    throw std::invalid_argument("LmtrInitializer: the model decodes 1.2 s segments; the task's horizon is " +
                                std::to_string(input.task.horizon) + " s");
  encodeTask(input.task, input.gamma, input.features, kind_, x_);
  frame_ = RelativeFrame::ofTask(input.task);
  lookup_result_ = lookup_.lookup(x_, z_);
  decoder_.decode(z_, x_, tau_);
  planner::Task task = input.task;
  task.goal = goalOfTau();
  task.gait = segmentGait(tau_, input.task, input.task.gait);
  prepared_ = true;
  return task;
}

planner::Task LmtrInitializer::prepareWithZ(const InitializerInput& input, const Eigen::Ref<const Eigen::VectorXd>& z) {
  if (z.size() != model_->z_dim || !z.allFinite())
    throw std::invalid_argument("LmtrInitializer::prepareWithZ: z of size " + std::to_string(z.size()) + " (the model's is " +
                                std::to_string(model_->z_dim) + ") or with NaN/inf");
  planner::Task task = prepare(input);
  z_ = z;
  decoder_.decode(z_, x_, tau_);
  task.goal = goalOfTau();
  task.gait = segmentGait(tau_, input.task, input.task.gait);
  return task;
}

planner::Task LmtrInitializer::prepareWithTau(const InitializerInput& input, const Eigen::Ref<const Eigen::VectorXd>& tau) {
  if (tau.size() != model_->tau_dim || !tau.allFinite())
    throw std::invalid_argument("LmtrInitializer::prepareWithTau: tau of size " + std::to_string(tau.size()) +
                                " (the model's is " + std::to_string(model_->tau_dim) + ") or with NaN/inf");
  planner::Task task = prepare(input);
  tau_ = tau;
  task.goal = goalOfTau();
  task.gait = segmentGait(tau_, input.task, input.task.gait);
  return task;
}

void projectOntoInitialState(const planner::TrajectoryProblem& problem, std::vector<double>* guess) {
  const planner::ProblemLayout& L = *problem.layout();
  if (static_cast<int>(guess->size()) != L.num_variables)
    throw std::invalid_argument("projectOntoInitialState: guess size differs from the problem's");
  std::vector<double>& v = *guess;
  const planner::InitialStateTarget& target = problem.initialStateTarget();
  const Vec3 rate = planner::euler::rateMatrix<double>(target.base.euler).lu().solve(target.base.angular_velocity);
  for (int d = 0; d < 3; ++d) {
    v[static_cast<std::size_t>(L.baseVar(0, bv::kPos + d))] = target.base.position[d];
    v[static_cast<std::size_t>(L.baseVar(0, bv::kVel + d))] = target.base.linear_velocity[d];
    v[static_cast<std::size_t>(L.baseVar(0, bv::kEuler + d))] = target.base.euler[d];
    v[static_cast<std::size_t>(L.baseVar(0, bv::kEulerRate + d))] = rate[d];
  }
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const Eigen::Vector2d& xy = target.foot_xy[static_cast<std::size_t>(i)];
    v[static_cast<std::size_t>(L.footVar(i, fv::kStance1Pos))] = xy.x();
    v[static_cast<std::size_t>(L.footVar(i, fv::kStance1Pos + 1))] = xy.y();
    v[static_cast<std::size_t>(L.footVar(i, fv::kStance1Pos + 2))] = L.terrain->height(xy.x(), xy.y()) + L.model.foot_radius;
    // The second stance on the terrain too (the problem's stance_on_terrain rows): the decoded
    // heights are a few millimetres off.
    const auto p2 = static_cast<std::size_t>(L.footVar(i, fv::kStance2Pos));
    v[p2 + 2] = L.terrain->height(v[p2], v[p2 + 1]) + L.model.foot_radius;
  }
  std::vector<double> lo(v.size()), hi(v.size());
  problem.variableBounds(lo.data(), hi.data());
  for (std::size_t j = 0; j < v.size(); ++j) v[j] = std::clamp(v[j], lo[j], std::max(lo[j], hi[j]));
}

void makeBaseC2(const planner::ProblemLayout& L, std::vector<double>* guess) {
  const int n = L.num_base_nodes;
  if (n < 3) return;
  std::vector<double>& v = *guess;
  const double h = L.params.dt_base_poly;
  const int m = n - 2;  // interior nodes
  std::vector<double> c(static_cast<std::size_t>(m)), d(static_cast<std::size_t>(m));
  for (int group : {bv::kPos, bv::kEuler}) {
    for (int dim = 0; dim < 3; ++dim) {
      const auto p = [&](int k) { return v[static_cast<std::size_t>(L.baseVar(k, group + dim))]; };
      const auto rate = [&](int k) -> double& { return v[static_cast<std::size_t>(L.baseVar(k, group + 3 + dim))]; };
      // Thomas algorithm on the diagonally dominant (1, 4, 1) system.
      for (int i = 0; i < m; ++i) {
        const int k = i + 1;
        double rhs = 3.0 * (p(k + 1) - p(k - 1)) / h;
        if (i == 0) rhs -= rate(0);
        if (i == m - 1) rhs -= rate(n - 1);
        const double diag = 4.0 - (i > 0 ? c[static_cast<std::size_t>(i - 1)] : 0.0);
        c[static_cast<std::size_t>(i)] = 1.0 / diag;
        d[static_cast<std::size_t>(i)] = (rhs - (i > 0 ? d[static_cast<std::size_t>(i - 1)] : 0.0)) / diag;
      }
      for (int i = m - 1; i >= 0; --i) {
        const double next = i < m - 1 ? rate(i + 2) : 0.0;
        rate(i + 1) = d[static_cast<std::size_t>(i)] - (i < m - 1 ? c[static_cast<std::size_t>(i)] * next : 0.0);
      }
    }
  }
}

void fitForcesToDynamics(const planner::TrajectoryProblem& problem, std::vector<double>* guess, double ridge) {
  const planner::ProblemLayout& L = *problem.layout();
  const auto group = std::find_if(problem.rowGroups().begin(), problem.rowGroups().end(),
                                  [](const planner::RowGroup& g) { return g.name == "dynamics"; });
  if (group == problem.rowGroups().end()) throw std::logic_error("fitForcesToDynamics: no 'dynamics' rows");
  std::vector<int> local(static_cast<std::size_t>(L.num_variables), -1), force_vars;
  for (const planner::FootLayout& f : L.feet)
    for (int j = f.offset + fv::kForces; j < f.offset + f.size; ++j) {
      local[static_cast<std::size_t>(j)] = static_cast<int>(force_vars.size());
      force_vars.push_back(j);
    }
  std::vector<double>& x = *guess;
  std::vector<double> g(static_cast<std::size_t>(problem.numConstraints())), lo(g.size()), hi(g.size());
  problem.constraints(x.data(), g.data());
  problem.constraintBounds(lo.data(), hi.data());
  std::vector<double> values(static_cast<std::size_t>(problem.jacobianNonZeros()));
  problem.jacobianValues(x.data(), values.data());
  const int rows = group->count, cols = static_cast<int>(force_vars.size());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd c(rows);
  for (int r = 0; r < rows; ++r) {
    const auto u = static_cast<std::size_t>(group->begin + r);
    c[r] = g[u] < lo[u] ? g[u] - lo[u] : (g[u] > hi[u] ? g[u] - hi[u] : 0.0);
  }
  for (std::size_t e = 0; e < values.size(); ++e) {
    const int r = problem.jacobianRows()[e] - group->begin;
    const int j = local[static_cast<std::size_t>(problem.jacobianCols()[e])];
    if (r >= 0 && r < rows && j >= 0) J(r, j) += values[e];
  }
  Eigen::MatrixXd JJt = J * J.transpose();
  JJt.diagonal().array() += ridge * std::max(1.0, JJt.diagonal().maxCoeff());
  const Eigen::VectorXd step = -J.transpose() * JJt.ldlt().solve(c);
  for (int j = 0; j < cols; ++j) x[static_cast<std::size_t>(force_vars[static_cast<std::size_t>(j)])] += step[j];
}

void snapToNearbyBounds(const planner::TrajectoryProblem& problem, double fraction, std::vector<double>* guess) {
  if (!(fraction >= 0.0 && fraction < 0.5)) throw std::invalid_argument("snapToNearbyBounds: fraction must be in [0, 0.5)");
  std::vector<double>& v = *guess;
  if (static_cast<int>(v.size()) != problem.numVariables())
    throw std::invalid_argument("snapToNearbyBounds: guess size differs from the problem's");
  std::vector<double> lo(v.size()), hi(v.size());
  problem.variableBounds(lo.data(), hi.data());
  for (std::size_t j = 0; j < v.size(); ++j) {
    if (!(lo[j] > -1e19 && hi[j] < 1e19 && hi[j] > lo[j])) continue;
    const double tol = fraction * (hi[j] - lo[j]);
    if (v[j] - lo[j] <= tol) v[j] = lo[j];
    else if (hi[j] - v[j] <= tol) v[j] = hi[j];
  }
}

std::vector<double> LmtrInitializer::guess(const planner::TrajectoryProblem& problem) {
  if (!prepared_) throw std::logic_error("LmtrInitializer::guess before prepare");
  std::vector<double> v = decodeSegment(tau_, frame_, *problem.layout());
  projectOntoInitialState(problem, &v);
  if (guess_options_.make_base_c2) {
    makeBaseC2(*problem.layout(), &v);
    projectOntoInitialState(problem, &v);
  }
  if (guess_options_.fit_forces) {
    fitForcesToDynamics(problem, &v, guess_options_.force_ridge);
    projectOntoInitialState(problem, &v);
  }
  if (guess_options_.snap_bound_fraction > 0.0) snapToNearbyBounds(problem, guess_options_.snap_bound_fraction, &v);
  return v;
}

std::vector<double> heuristicGuessWithSegmentFootholds(const planner::TrajectoryProblem& problem,
                                                       const Eigen::Ref<const Eigen::VectorXd>& tau,
                                                       const RelativeFrame& frame) {
  const planner::ProblemLayout& L = *problem.layout();
  std::vector<double> v = init::naiveGuess(problem);
  const std::vector<double> lmtr = decodeSegment(tau, frame, L);
  const double swing_height = problem.task().gait.swing_height;
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const auto at = [&](const std::vector<double>& src, int local) {
      const auto j = static_cast<std::size_t>(L.footVar(i, local));
      return Vec3(src[j], src[j + 1], src[j + 2]);
    };
    const Vec3 p1 = at(v, fv::kStance1Pos);
    Vec3 p2 = at(lmtr, fv::kStance2Pos);
    p2.z() = L.terrain->height(p2.x(), p2.y()) + L.model.foot_radius;
    Vec3 apex = 0.5 * (p1 + p2);
    apex.z() = std::max(p1.z(), p2.z()) + swing_height;
    const double sw = v[static_cast<std::size_t>(L.footVar(i, fv::kSwingDuration))];
    const Vec3 va = 1.5 * (p2 - p1) / sw;
    for (int d = 0; d < 3; ++d) {
      v[static_cast<std::size_t>(L.footVar(i, fv::kStance2Pos + d))] = p2[d];
      v[static_cast<std::size_t>(L.footVar(i, fv::kApexPos + d))] = apex[d];
    }
    v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY))] = va.x();
    v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY + 1))] = va.y();
  }
  projectOntoInitialState(problem, &v);
  return v;
}

void reusePreviousPlan(const planner::TrajectoryProblem& problem, const planner::Solution& previous, double shift,
                       std::vector<double>* guess) {
  const planner::ProblemLayout& L = *problem.layout();
  if (static_cast<int>(guess->size()) != L.num_variables)
    throw std::invalid_argument("reusePreviousPlan: guess size differs from the problem's");
  if (!previous.valid() || !(shift >= 0.0) || shift >= previous.horizon()) return;
  std::vector<double>& v = *guess;
  const std::vector<double> decoded = v;
  const auto get = [&](const std::vector<double>& src, int k, int comp) {
    return Vec3(src[static_cast<std::size_t>(L.baseVar(k, comp))], src[static_cast<std::size_t>(L.baseVar(k, comp + 1))],
                src[static_cast<std::size_t>(L.baseVar(k, comp + 2))]);
  };
  const auto put = [&](int k, int comp, const Vec3& a) {
    for (int d = 0; d < 3; ++d) v[static_cast<std::size_t>(L.baseVar(k, comp + d))] = a[d];
  };
  const int N = L.num_base_nodes - 1;
  const double dt = L.horizon / N;
  const double yaw0 = problem.task().start.euler[2];
  int last = 0;
  for (int k = 1; k <= N; ++k) {
    const double tau = shift + k * dt;
    if (tau > previous.horizon() + 1e-9) break;
    const planner::PlanSample s = previous.sample(std::min(tau, previous.horizon()));
    Vec3 e = s.base_euler;
    e[2] = yaw0 + wrapAngle(e[2] - yaw0);
    put(k, bv::kPos, s.base_position);
    put(k, bv::kVel, s.base_linear_velocity);
    put(k, bv::kEuler, e);
    put(k, bv::kEulerRate, planner::euler::rateMatrix<double>(e).lu().solve(s.base_angular_velocity));
    last = k;
  }
  if (last == 0) return;
  // After the previous plan's end: constant-acceleration extrapolation of its last state. Then a
  // quintic correction over the last kBlendWindow seconds (zero value, rate and second derivative
  // where it starts) brings the end to the decoded segment's final pose and rate, the goal the
  // task was given. (The decoded interior has millimetre errors that are m/s^2 in the
  // acceleration rows; the previous plan's part is already feasible.)
  constexpr double kBlendWindow = 0.6;
  const planner::PlanSample seam = previous.sample(std::min(shift + last * dt, previous.horizon()));
  const Vec3 a_lin = seam.base_linear_acceleration;
  Vec3 a_eul = Vec3::Zero();
  {
    const Vec3 e0 = get(v, last, bv::kEuler), ed0 = get(v, last, bv::kEulerRate);
    a_eul = planner::euler::rateMatrix<double>(e0).lu().solve(
        seam.base_angular_acceleration - planner::euler::rateMatrixDot<double>(e0, ed0) * ed0);
  }
  for (int group : {bv::kPos, bv::kEuler}) {
    const Vec3 p0 = get(v, last, group), r0 = get(v, last, group + 3);
    const Vec3 acc = group == bv::kPos ? a_lin : a_eul;
    for (int k = last + 1; k <= N; ++k) {
      const double t = (k - last) * dt;
      put(k, group, p0 + r0 * t + 0.5 * acc * t * t);
      put(k, group + 3, r0 + acc * t);
    }
    const Vec3 dp = get(decoded, N, group) - get(v, N, group), dr = get(decoded, N, group + 3) - get(v, N, group + 3);
    const double W = std::min(kBlendWindow, L.horizon);
    for (int k = 1; k <= N; ++k) {
      const double s = (k * dt - (L.horizon - W)) / W;  // 0 where the blend starts, 1 at the end
      if (s <= 0.0) continue;
      // Quintic basis with zero value, rate, second derivative at s = 0 and (value, rate, 0) at s = 1.
      const double s2 = s * s, s3 = s2 * s;
      const double g0 = s3 * (10.0 - 15.0 * s + 6.0 * s2), g1 = s3 * (-4.0 + 7.0 * s - 3.0 * s2);
      const double dg0 = s2 * (30.0 - 60.0 * s + 30.0 * s2) / W, dg1 = s2 * (-12.0 + 28.0 * s - 15.0 * s2) / W;
      put(k, group, get(v, k, group) + g0 * dp + g1 * W * dr);
      put(k, group + 3, get(v, k, group + 3) + dg0 * dp + dg1 * W * dr);
    }
  }
  // Feet: the previous plan's next swing where it is the new problem's first swing.
  const planner::ProblemLayout& P = previous.layout();
  const std::vector<double>& pv = previous.variables();
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootLayout& f = L.feet[static_cast<std::size_t>(i)];
    const planner::FootSchedule sp = previous.schedule(i);
    const bool before_swing = (sp.starts_in_swing && shift < sp.window_start) || shift < sp.lift_off;
    if (!before_swing) continue;
    const double st1 = (sp.lift_off - shift) - f.t_start, sw = sp.touchdown - sp.lift_off;
    const double st2 = L.horizon - (sp.touchdown - shift);
    if (!(st1 >= L.params.min_stance && st2 >= L.params.min_stance)) continue;
    // Only where the problem's contact timing is that plan's (else the durations would be
    // clipped into another duration window and the base would not match the contacts).
    if (std::abs(st1 - f.nominal_stance1) > 0.03 || std::abs(sw - f.nominal_swing) > L.params.duration_window) continue;
    double* b = v.data() + f.offset;
    const int po = P.feet[static_cast<std::size_t>(i)].offset;
    b[fv::kStance1Duration] = st1;
    b[fv::kSwingDuration] = sw;
    for (int d = 0; d < 3; ++d) {
      b[fv::kApexPos + d] = pv[static_cast<std::size_t>(po + fv::kApexPos + d)];
      b[fv::kStance2Pos + d] = sp.stance2[d];
    }
    for (int d = 0; d < 2; ++d) b[fv::kApexVelXY + d] = pv[static_cast<std::size_t>(po + fv::kApexVelXY + d)];
    b[fv::kTouchdownVz] = pv[static_cast<std::size_t>(po + fv::kTouchdownVz)];
  }
  // Forces at the nodes whose time the previous plan covers with the foot in contact.
  const double mg = L.model.mass * L.model.gravity;
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const planner::FootLayout& f = L.feet[ui];
    const double* params = v.data() + f.offset;
    for (int j = 0; j < f.force.numPhases(); ++j) {
      const auto& phase = f.force.phase(j);
      if (!phase.contact || phase.polys.empty()) continue;
      const double t0 = f.force.phaseStart(params, j), dur = f.force.phaseDuration(params, j);
      const double n = static_cast<double>(phase.polys.size());
      for (std::size_t p = 0; p < phase.polys.size(); ++p) {
        for (int end = 0; end < 2; ++end) {
          const spline::SplineNode& node = f.force.node(phase.polys[p][static_cast<std::size_t>(end)]);
          const double tau = t0 + (static_cast<double>(p) + end) * dur / n + shift;
          const double h = 1e-4;
          if (tau - h < 0.0 || tau + h > previous.horizon()) continue;
          const planner::PlanSample s = previous.sample(tau);
          if (!s.contact[ui] || !previous.sample(tau - h).contact[ui] || !previous.sample(tau + h).contact[ui]) continue;
          const Vec3 fval = s.foot_force[ui] / mg;
          const Vec3 fdot = (previous.sample(tau + h).foot_force[ui] - previous.sample(tau - h).foot_force[ui]) / (2.0 * h * mg);
          for (int c = 0; c < 3; ++c) {
            if (node.value_param[static_cast<std::size_t>(c)] != spline::kConstant)
              v[static_cast<std::size_t>(f.offset + node.value_param[static_cast<std::size_t>(c)])] = fval[c];
            if (node.deriv_param[static_cast<std::size_t>(c)] != spline::kConstant)
              v[static_cast<std::size_t>(f.offset + node.deriv_param[static_cast<std::size_t>(c)])] = fdot[c];
          }
        }
      }
    }
  }
}

std::unique_ptr<TrajectoryInitializer> makeInitializer(const InitializerConfig& config) {
  if (config.type == "heuristic") return std::make_unique<HeuristicInitializer>();
  if (config.type == "lmtr") {
    if (config.lmtr_model.empty()) throw std::invalid_argument("initializer 'lmtr' needs a model file (lmtr_model)");
    return LmtrInitializer::fromFile(config.lmtr_model, config.lmtr_kind);
  }
  throw std::invalid_argument("unknown initializer '" + config.type + "' (expected 'heuristic' or 'lmtr')");
}

}  // namespace stride::lmtr
