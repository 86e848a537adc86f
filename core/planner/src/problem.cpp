#include <stride/planner/problem.hpp>

#include <stride/planner/euler.hpp>

#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace stride::planner {

namespace {

constexpr double kInf = 1e20;  // Ipopt treats |bound| >= 1e19 as infinite
constexpr const char* kFootNames[kNumFeet] = {"LF", "RF", "LH", "RH"};

using spline::PhaseSpline;
using spline::SplineNode;

Eigen::Matrix3d skew(const Vec3& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// I_w dw/dt + w x I_w w for Euler angles, rates and accelerations (world frame), templated so a
// 9-dimensional dual number gives its exact Jacobian.
template <typename T>
euler::V3<T> angularMomentumRate(const euler::V3<T>& th, const euler::V3<T>& thd, const euler::V3<T>& thdd,
                                 const Mat3& inertia_base) {
  const euler::M3<T> R = euler::rotation<T>(th);
  const euler::M3<T> Iw = R * inertia_base.cast<T>() * R.transpose();
  const euler::M3<T> M = euler::rateMatrix<T>(th);
  const euler::M3<T> Md = euler::rateMatrixDot<T>(th, thd);
  const euler::V3<T> w = M * thd;
  const euler::V3<T> wd = Md * thd + M * thdd;
  return Iw * wd + w.cross(Iw * w);
}

using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 9, 1>>;

// Value and Jacobian (3 x 9, columns theta, dtheta, ddtheta) of angularMomentumRate.
void angularMomentumRateJacobian(const Vec3& th, const Vec3& thd, const Vec3& thdd, const Mat3& I, Vec3* value,
                                 Eigen::Matrix<double, 3, 9>* jac) {
  euler::V3<Dual> a, b, c;
  for (int k = 0; k < 3; ++k) {
    a[k] = Dual(th[k], 9, k);
    b[k] = Dual(thd[k], 9, 3 + k);
    c[k] = Dual(thdd[k], 9, 6 + k);
  }
  const euler::V3<Dual> r = angularMomentumRate<Dual>(a, b, c, I);
  for (int d = 0; d < 3; ++d) {
    (*value)[d] = r[d].value();
    jac->row(d) = r[d].derivatives().transpose();
  }
}

// Counts, records or fills Jacobian entries in one fixed order: the same code path gives the
// pattern and the values, so they cannot disagree, and filling needs no search.
struct JacWriter {
  enum Mode { kCount, kStructure, kValues } mode = kCount;
  int* rows = nullptr;
  int* cols = nullptr;
  double* values = nullptr;
  int n = 0;
  void put(int r, int c, double v) {
    if (mode == kValues)
      values[n] = v;
    else if (mode == kStructure) {
      rows[n] = r;
      cols[n] = c;
    }
    ++n;
  }
};

// Terrain normal and two unit tangents at a point, with their derivatives w.r.t. (x, y).
struct TerrainFrame {
  Vec3 n, t1, t2;
  Vec3 dn[2], dt1[2], dt2[2];
};

TerrainFrame terrainFrame(const terrain::HeightSample& hs) {
  const double gx = hs.gradient.x(), gy = hs.gradient.y();
  const Vec3 nr(-gx, -gy, 1.0), tr(1.0, 0.0, gx);
  const double nn = nr.norm(), tn = tr.norm();
  TerrainFrame f;
  f.n = nr / nn;
  f.t1 = tr / tn;
  f.t2 = f.n.cross(f.t1);
  const Eigen::Matrix3d Pn = (Eigen::Matrix3d::Identity() - f.n * f.n.transpose()) / nn;
  const Eigen::Matrix3d Pt = (Eigen::Matrix3d::Identity() - f.t1 * f.t1.transpose()) / tn;
  // d/dgx, d/dgy of the unit vectors.
  const Vec3 dn_gx = Pn * Vec3(-1, 0, 0), dn_gy = Pn * Vec3(0, -1, 0);
  const Vec3 dt_gx = Pt * Vec3(0, 0, 1), dt_gy = Vec3::Zero();
  const Vec3 dt2_gx = dn_gx.cross(f.t1) + f.n.cross(dt_gx), dt2_gy = dn_gy.cross(f.t1) + f.n.cross(dt_gy);
  for (int k = 0; k < 2; ++k) {  // chain with dg/dx_k = column k of the Hessian
    const double hx = hs.hessian(0, k), hy = hs.hessian(1, k);
    f.dn[k] = dn_gx * hx + dn_gy * hy;
    f.dt1[k] = dt_gx * hx + dt_gy * hy;
    f.dt2[k] = dt2_gx * hx + dt2_gy * hy;
  }
  return f;
}

bool finite3(const Vec3& v) { return v.allFinite(); }

}  // namespace

// ---------------------------------------------------------------------------------------------
void PlannerModel::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("PlannerModel: " + what); };
  if (!(mass > 0.0) || !std::isfinite(mass)) fail("mass must be > 0");
  if (!inertia_base.allFinite() || inertia_base.determinant() <= 0.0) fail("inertia_base must be positive definite");
  for (int i = 0; i < kNumFeet; ++i) {
    if (!finite3(nominal_foot[i])) fail(std::string("nominal_foot of ") + kFootNames[i] + " is not finite");
    const auto& sq = range_of_motion[i];
    if ((sq.scaling.array() <= 0.0).any() || !sq.scaling.allFinite())
      fail(std::string("range_of_motion scaling of ") + kFootNames[i] + " must be > 0");
    if ((sq.exponent.array() < 2.0).any() || !sq.exponent.allFinite())
      fail(std::string("range_of_motion exponent of ") + kFootNames[i] + " must be >= 2");
  }
  if (!(nominal_height > 0.0)) fail("nominal_height must be > 0");
  if (!(foot_radius >= 0.0)) fail("foot_radius must be >= 0");
  if (!(gravity > 0.0)) fail("gravity must be > 0");
  if (!(friction > 0.0)) fail("friction must be > 0");
  if (!(max_normal_force >= 0.0)) fail("max_normal_force must be >= 0");
}

void PlannerParams::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("PlannerParams: " + what); };
  if (!(dt_base_poly > 0.0)) fail("dt_base_poly must be > 0");
  if (!(dt_dynamics > 0.0)) fail("dt_dynamics must be > 0");
  if (!(dt_range_of_motion > 0.0)) fail("dt_range_of_motion must be > 0");
  if (!(min_stance > 0.0) || !(max_stance >= min_stance)) fail("stance duration bounds must satisfy 0 < min <= max");
  if (!(min_swing > 0.0) || !(max_swing >= min_swing)) fail("swing duration bounds must satisfy 0 < min <= max");
  if (!(max_touchdown_speed >= 0.0)) fail("max_touchdown_speed must be >= 0");
  if (force_polys_per_stance < 2) fail("force_polys_per_stance must be >= 2");
  if (!(max_pitch_roll > 0.0 && max_pitch_roll < 1.5)) fail("max_pitch_roll must be in (0, 1.5)");
}

void Task::validate(const PlannerModel& model, const PlannerParams& params) const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("Task: " + what); };
  if (!terrain) fail("no terrain");
  if (!std::isfinite(horizon) || horizon <= 0.0) fail("horizon must be > 0 (got " + std::to_string(horizon) + ")");
  if (horizon < 2.0 * params.dt_base_poly - 1e-9) fail("horizon shorter than two base polynomials");
  if (!finite3(start.position) || !finite3(start.euler) || !finite3(start.linear_velocity) ||
      !finite3(start.angular_velocity))
    fail("start base state has a non-finite value");
  if (std::abs(start.euler[0]) > params.max_pitch_roll || std::abs(start.euler[1]) > params.max_pitch_roll)
    fail("start roll/pitch beyond max_pitch_roll");
  if (!std::isfinite(goal.x) || !std::isfinite(goal.y) || !std::isfinite(goal.yaw)) fail("goal has a non-finite value");
  const double ground = terrain->height(start.position.x(), start.position.y());
  if (!(start.position.z() > ground + model.foot_radius))
    fail("start base is below the terrain");
  const double tol = 0.02;
  for (int i = 0; i < kNumFeet; ++i) {
    const FootState& f = feet[i];
    const std::string name = kFootNames[i];
    if (!finite3(f.position) || !finite3(f.velocity) || !std::isfinite(f.time_in_phase) ||
        !std::isfinite(f.swing_duration) || !f.touchdown_xy.allFinite())
      fail("foot " + name + " has a non-finite value");
    if (f.time_in_phase < 0.0) fail("foot " + name + " time_in_phase < 0");
    const double h = terrain->height(f.position.x(), f.position.y()) + model.foot_radius;
    if (f.position.z() < h - tol)
      fail("foot " + name + " is " + std::to_string(h - f.position.z()) + " m below the terrain surface");
    if (f.phase == FootPhase::kStance && f.position.z() > h + tol)
      fail("stance foot " + name + " is " + std::to_string(f.position.z() - h) + " m above the terrain");
    if (f.phase == FootPhase::kSwing) {
      if (!(f.swing_duration > f.time_in_phase))
        fail("swing foot " + name + " has swing_duration <= time_in_phase");
      const double remaining = f.swing_duration - f.time_in_phase;
      if (remaining + 2 * params.min_stance + params.min_swing > horizon)
        fail("swing foot " + name + " lands too late for a stance-swing-stance in the horizon");
    } else if (f.time_in_phase + horizon < params.min_stance + params.min_swing + params.min_stance) {
      fail("horizon too short for a stance-swing-stance of foot " + name);
    }
  }
  // Reachability: a straight line at a speed the SRBD with this gait can plausibly make.
  const double dist = std::hypot(goal.x - start.position.x(), goal.y - start.position.y());
  const double max_speed = 1.5;  // m/s; ANYmal C trots at up to ~1 m/s
  if (dist > max_speed * horizon)
    fail("goal out of reach: " + std::to_string(dist) + " m in " + std::to_string(horizon) + " s needs more than " +
         std::to_string(max_speed) + " m/s");
  // Each stance-start foot must be reachable from the base at all (far outside range of motion
  // means a wrong state, not a hard plan).
  const Mat3 R = euler::rotation<double>(start.euler);
  for (int i = 0; i < kNumFeet; ++i) {
    const Vec3 u = R.transpose() * (feet[i].position - start.position) - model.nominal_foot[i];
    const Vec3& A = model.range_of_motion[i].scaling;
    if ((u.cwiseAbs().array() > 2.0 * A.array()).any())
      fail(std::string("foot ") + kFootNames[i] + " is far outside its range of motion at the start");
  }
}

InitialStateTarget initialStateTargetFromTask(const Task& task) {
  InitialStateTarget t;
  t.base = task.start;
  for (int i = 0; i < kNumFeet; ++i) {
    const FootState& f = task.feet[i];
    t.foot_xy[i] = f.phase == FootPhase::kSwing ? f.touchdown_xy : Vec2(f.position.x(), f.position.y());
  }
  return t;
}

std::string ProblemLayout::variableName(int index) const {
  std::ostringstream s;
  const int nb = num_base_nodes * base_var::kStride;
  static const char* comp[] = {"r_x", "r_y", "r_z", "v_x", "v_y", "v_z", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw"};
  if (index < nb) {
    s << "base[" << index / base_var::kStride << "]." << comp[index % base_var::kStride];
    return s.str();
  }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = feet[i];
    if (index < f.offset || index >= f.offset + f.size) continue;
    const int l = index - f.offset;
    s << kFootNames[i] << ".";
    static const char* xyz = "xyz";
    if (l == foot_var::kStance1Duration) s << "T_stance1";
    else if (l == foot_var::kSwingDuration) s << "T_swing";
    else if (l < foot_var::kApexPos) s << "P1_" << xyz[l - foot_var::kStance1Pos];
    else if (l < foot_var::kApexVelXY) s << "apex_" << xyz[l - foot_var::kApexPos];
    else if (l < foot_var::kTouchdownVz) s << "apex_v" << xyz[l - foot_var::kApexVelXY];
    else if (l == foot_var::kTouchdownVz) s << "touchdown_vz";
    else if (l < foot_var::kForces) s << "P2_" << xyz[l - foot_var::kStance2Pos];
    else {
      const int k = (l - foot_var::kForces) / 6, c = (l - foot_var::kForces) % 6;
      s << "force[" << k << "]." << (c < 3 ? "f" : "df") << xyz[c % 3];
    }
    return s.str();
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
struct TrajectoryProblem::Impl {
  std::shared_ptr<ProblemLayout> L;
  struct DynSample {
    double t;
    int poly;
    double s;
    std::array<bool, kNumFeet> active;
  };
  struct RomSample {
    int foot;
    double t;
    int poly;
    double s;
  };
  std::vector<DynSample> dyn;
  std::vector<RomSample> rom;
  int row_init_base = 0, row_init_feet = 0, row_goal = 0, num_goal = 0, row_acc = 0, row_dyn = 0, row_rom = 0,
      row_terrain = 0, row_clear = 0, row_force = 0, row_dur = 0, num_rows = 0;
  std::vector<double> g_lo, g_hi, x_lo, x_hi;
  std::array<double, 12> base_target{};
  std::array<Vec2, kNumFeet> foot_target;
  double goal_yaw = 0.0, task_goal_x = 0.0, task_goal_y = 0.0;
  Vec3 v_ref = Vec3::Zero();
  double force_scale = 0.0;  // m g
  double max_fn = 0.0;       // in units of m g
  double mu_pyr = 0.0;
  mutable std::array<PhaseSpline::Eval, kNumFeet> motion_eval, force_eval;
  mutable std::vector<double> g_scratch;

  void evalAll(const double* x, double* g, JacWriter* w) const;
  void setTarget(const InitialStateTarget& t) {
    base_target = {};
    for (int d = 0; d < 3; ++d) {
      base_target[base_var::kPos + d] = t.base.position[d];
      base_target[base_var::kVel + d] = t.base.linear_velocity[d];
      base_target[base_var::kEuler + d] = t.base.euler[d];
    }
    const Vec3 rates = euler::rateMatrix<double>(t.base.euler).lu().solve(t.base.angular_velocity);
    for (int d = 0; d < 3; ++d) base_target[base_var::kEulerRate + d] = rates[d];
    foot_target = t.foot_xy;
  }
};

TrajectoryProblem::~TrajectoryProblem() = default;
int TrajectoryProblem::numVariables() const { return layout_->num_variables; }

TrajectoryProblem::TrajectoryProblem(const PlannerModel& model, const PlannerParams& params, const Task& task)
    : impl_(std::make_unique<Impl>()), task_(task) {
  model.validate();
  params.validate();
  task.validate(model, params);
  Impl& I = *impl_;
  auto L = std::make_shared<ProblemLayout>();
  I.L = L;
  L->model = model;
  L->params = params;
  L->terrain = task.terrain;
  const int num_polys = static_cast<int>(std::lround(task.horizon / params.dt_base_poly));
  L->num_base_nodes = num_polys + 1;
  L->horizon = num_polys * params.dt_base_poly;
  L->base_linear = spline::NodeSpline(num_polys, params.dt_base_poly, base_var::kPos, base_var::kVel, base_var::kStride);
  L->base_angular =
      spline::NodeSpline(num_polys, params.dt_base_poly, base_var::kEuler, base_var::kEulerRate, base_var::kStride);
  int offset = L->num_base_nodes * base_var::kStride;
  const int P = params.force_polys_per_stance;
  for (int i = 0; i < kNumFeet; ++i) {
    FootLayout& f = L->feet[i];
    const FootState& fs = task.feet[i];
    f.starts_in_swing = fs.phase == FootPhase::kSwing;
    f.t_start = f.starts_in_swing ? fs.swing_duration - fs.time_in_phase : -fs.time_in_phase;
    f.fixed_swing_p0 = fs.position;
    f.fixed_swing_v0 = fs.velocity;
    f.stance1_force_nodes = f.starts_in_swing ? P - 1 : P;
    f.stance2_force_nodes = P;
    f.offset = offset;
    f.size = foot_var::kForces + 6 * (f.stance1_force_nodes + f.stance2_force_nodes);
    offset += f.size;

    // Motion: stance (constant P1), swing (P1 -> apex -> P2, touchdown vz free), stance (P2).
    std::vector<SplineNode> mn(4);
    for (int d = 0; d < 3; ++d) {
      mn[0].value_param[d] = foot_var::kStance1Pos + d;
      mn[1].value_param[d] = foot_var::kApexPos + d;
      mn[2].value_param[d] = foot_var::kStance2Pos + d;
      mn[3].value_param[d] = foot_var::kStance2Pos + d;
    }
    mn[1].deriv_param[0] = foot_var::kApexVelXY;
    mn[1].deriv_param[1] = foot_var::kApexVelXY + 1;
    mn[2].deriv_param[2] = foot_var::kTouchdownVz;
    std::vector<PhaseSpline::Phase> mp(3);
    mp[0] = {foot_var::kStance1Duration, true, {{0, 0}}};
    mp[1] = {foot_var::kSwingDuration, false, {{0, 1}, {1, 2}}};
    mp[2] = {PhaseSpline::kRemainder, true, {{3, 3}}};
    f.motion = PhaseSpline(f.t_start, L->horizon, mp, mn, f.size);

    // Forces: node 0 is the constant zero; free nodes follow.
    std::vector<SplineNode> fn(1);
    auto addFree = [&](int k) {
      SplineNode n;
      for (int d = 0; d < 3; ++d) {
        n.value_param[d] = foot_var::kForces + 6 * k + d;
        n.deriv_param[d] = foot_var::kForces + 6 * k + 3 + d;
      }
      fn.push_back(n);
      return static_cast<int>(fn.size()) - 1;
    };
    std::vector<int> seq1, seq2;
    if (f.starts_in_swing) seq1.push_back(0);
    for (int k = 0; k < f.stance1_force_nodes; ++k) seq1.push_back(addFree(k));
    seq1.push_back(0);
    seq2.push_back(0);
    for (int k = 0; k < f.stance2_force_nodes; ++k) seq2.push_back(addFree(f.stance1_force_nodes + k));
    auto polysOf = [](const std::vector<int>& seq) {
      std::vector<std::array<int, 2>> p;
      for (size_t q = 0; q + 1 < seq.size(); ++q) p.push_back({seq[q], seq[q + 1]});
      return p;
    };
    std::vector<PhaseSpline::Phase> fp(3);
    fp[0] = {foot_var::kStance1Duration, true, polysOf(seq1)};
    fp[1] = {foot_var::kSwingDuration, false, {{0, 0}}};
    fp[2] = {PhaseSpline::kRemainder, true, polysOf(seq2)};
    f.force = PhaseSpline(f.t_start, L->horizon, fp, fn, f.size);
    I.motion_eval[i] = f.motion.makeEval();
    I.force_eval[i] = f.force.makeEval();
  }
  L->num_variables = offset;
  layout_ = L;

  I.force_scale = model.mass * model.gravity;
  I.max_fn = model.max_normal_force > 0.0 ? model.max_normal_force / I.force_scale : 2.0;
  I.mu_pyr = params.inner_friction_pyramid ? model.friction / std::sqrt(2.0) : model.friction;
  // Goal yaw unwrapped to the branch nearest the start yaw.
  I.goal_yaw = task.goal.yaw + 2.0 * M_PI * std::round((task.start.euler[2] - task.goal.yaw) / (2.0 * M_PI));
  I.task_goal_x = task.goal.x;
  I.task_goal_y = task.goal.y;
  I.v_ref = Vec3((task.goal.x - task.start.position.x()) / L->horizon,
                 (task.goal.y - task.start.position.y()) / L->horizon, 0.0);
  target_ = initialStateTargetFromTask(task);
  I.setTarget(target_);

  // Time samples.
  const double eps = 1e-9;
  const int nd = static_cast<int>(std::lround(L->horizon / params.dt_dynamics));
  for (int k = 0; k <= nd; ++k) {
    Impl::DynSample s;
    s.t = std::min(k * params.dt_dynamics, L->horizon);
    s.poly = std::min(static_cast<int>(std::floor(s.t / params.dt_base_poly + eps)), num_polys - 1);
    s.s = s.t - s.poly * params.dt_base_poly;
    for (int i = 0; i < kNumFeet; ++i) s.active[i] = s.t >= L->feet[i].t_start - eps;
    I.dyn.push_back(s);
  }
  const int nr = static_cast<int>(std::lround(L->horizon / params.dt_range_of_motion));
  for (int i = 0; i < kNumFeet; ++i)
    for (int k = 0; k <= nr; ++k) {
      Impl::RomSample s;
      s.foot = i;
      s.t = std::min(k * params.dt_range_of_motion, L->horizon);
      if (s.t < L->feet[i].t_start - eps) continue;
      s.poly = std::min(static_cast<int>(std::floor(s.t / params.dt_base_poly + eps)), num_polys - 1);
      s.s = s.t - s.poly * params.dt_base_poly;
      I.rom.push_back(s);
    }

  // Rows.
  int row = 0;
  auto group = [&](const char* name, int count) {
    groups_.push_back({name, row, count});
    const int b = row;
    row += count;
    return b;
  };
  I.row_init_base = group("initial_base", 12);
  I.row_init_feet = group("initial_feet", 2 * kNumFeet);
  I.num_goal = task.goal.stop ? 9 : 3;
  I.row_goal = group("goal", I.num_goal);
  I.row_acc = group("base_acceleration_continuity", 6 * (L->num_base_nodes - 2));
  I.row_dyn = group("dynamics", 6 * static_cast<int>(I.dyn.size()));
  I.row_rom = group("range_of_motion", static_cast<int>(I.rom.size()));
  I.row_terrain = group("stance_on_terrain", 2 * kNumFeet);
  I.row_clear = group("swing_clearance", 3 * kNumFeet);
  int num_force_nodes = 0;
  for (const auto& f : L->feet) num_force_nodes += f.stance1_force_nodes + f.stance2_force_nodes;
  I.row_force = group("force_friction", 5 * num_force_nodes);
  I.row_dur = group("phase_durations", kNumFeet);
  I.num_rows = num_rows_ = row;

  // Constraint bounds.
  I.g_lo.assign(row, 0.0);
  I.g_hi.assign(row, 0.0);
  for (int r = I.row_acc; r < I.row_acc + 6 * (L->num_base_nodes - 2); ++r) I.g_lo[r] = I.g_hi[r] = 0.0;
  for (int r = I.row_rom; r < I.row_terrain; ++r) {
    I.g_lo[r] = -kInf;
    I.g_hi[r] = 1.0;
  }
  for (int i = 0; i < kNumFeet; ++i) {
    I.g_lo[I.row_clear + 3 * i] = params.apex_clearance;
    I.g_lo[I.row_clear + 3 * i + 1] = params.swing_clearance;
    I.g_lo[I.row_clear + 3 * i + 2] = params.swing_clearance;
    for (int k = 0; k < 3; ++k) I.g_hi[I.row_clear + 3 * i + k] = kInf;
  }
  for (int k = 0; k < num_force_nodes; ++k) {
    const int r = I.row_force + 5 * k;
    I.g_lo[r] = 0.0;
    I.g_hi[r] = I.max_fn;
    for (int q = 1; q < 5; ++q) {
      I.g_lo[r + q] = -kInf;
      I.g_hi[r + q] = 0.0;
    }
  }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L->feet[i];
    I.g_lo[I.row_dur + i] = -kInf;
    I.g_hi[I.row_dur + i] = (L->horizon - f.t_start) - params.min_stance;
  }

  // Variable bounds.
  I.x_lo.assign(L->num_variables, -kInf);
  I.x_hi.assign(L->num_variables, kInf);
  for (int k = 0; k < L->num_base_nodes; ++k)
    for (int d = 0; d < 2; ++d) {
      I.x_lo[L->baseVar(k, base_var::kEuler + d)] = -params.max_pitch_roll;
      I.x_hi[L->baseVar(k, base_var::kEuler + d)] = params.max_pitch_roll;
    }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L->feet[i];
    const double elapsed = f.starts_in_swing ? 0.0 : task.feet[i].time_in_phase;
    I.x_lo[f.offset + foot_var::kStance1Duration] =
        std::max(params.min_stance, f.starts_in_swing ? params.min_stance : elapsed + params.lift_off_margin);
    I.x_hi[f.offset + foot_var::kStance1Duration] =
        std::max(I.x_lo[f.offset + foot_var::kStance1Duration],
                 std::min(params.max_stance, (L->horizon - f.t_start) - params.min_swing - params.min_stance));
    I.x_lo[f.offset + foot_var::kSwingDuration] = params.min_swing;
    I.x_hi[f.offset + foot_var::kSwingDuration] = params.max_swing;
    I.x_lo[f.offset + foot_var::kTouchdownVz] = -params.max_touchdown_speed;
    I.x_hi[f.offset + foot_var::kTouchdownVz] = 0.0;
  }

  // Jacobian pattern, recorded once at a representative point (the pattern never depends on x).
  std::vector<double> x0(L->num_variables, 0.0);
  for (int i = 0; i < L->num_variables; ++i)
    if (I.x_lo[i] > -kInf && I.x_hi[i] < kInf) x0[i] = 0.5 * (I.x_lo[i] + I.x_hi[i]);
  I.g_scratch.assign(row, 0.0);
  JacWriter count;
  I.evalAll(x0.data(), I.g_scratch.data(), &count);
  jac_rows_.resize(count.n);
  jac_cols_.resize(count.n);
  JacWriter st;
  st.mode = JacWriter::kStructure;
  st.rows = jac_rows_.data();
  st.cols = jac_cols_.data();
  I.evalAll(x0.data(), I.g_scratch.data(), &st);
}

void TrajectoryProblem::variableBounds(double* lower, double* upper) const {
  std::copy(impl_->x_lo.begin(), impl_->x_lo.end(), lower);
  std::copy(impl_->x_hi.begin(), impl_->x_hi.end(), upper);
}

void TrajectoryProblem::constraintBounds(double* lower, double* upper) const {
  std::copy(impl_->g_lo.begin(), impl_->g_lo.end(), lower);
  std::copy(impl_->g_hi.begin(), impl_->g_hi.end(), upper);
}

void TrajectoryProblem::setInitialStateTarget(const InitialStateTarget& target) {
  target_ = target;
  impl_->setTarget(target);
}

void TrajectoryProblem::constraints(const double* x, double* g) const { impl_->evalAll(x, g, nullptr); }

void TrajectoryProblem::jacobianValues(const double* x, double* values) const {
  JacWriter w;
  w.mode = JacWriter::kValues;
  w.values = values;
  impl_->evalAll(x, impl_->g_scratch.data(), &w);
}

double TrajectoryProblem::maxViolation(const double* x, std::string* group) const {
  std::vector<double> g(num_rows_);
  constraints(x, g.data());
  double worst = 0.0;
  int worst_row = -1;
  for (int r = 0; r < num_rows_; ++r) {
    const double v = std::max({impl_->g_lo[r] - g[r], g[r] - impl_->g_hi[r], 0.0});
    if (v > worst) {
      worst = v;
      worst_row = r;
    }
  }
  if (group) {
    *group = "";
    for (const auto& gr : groups_)
      if (worst_row >= gr.begin && worst_row < gr.begin + gr.count) *group = gr.name;
  }
  return worst;
}

// ---------------------------------------------------------------------------------------------
double TrajectoryProblem::cost(const double* x) const {
  const ProblemLayout& L = *layout_;
  const PlannerParams& p = L.params;
  double c = 0.0;
  for (int k = 0; k < L.num_base_nodes; ++k) {
    const Eigen::Map<const Vec3> v(x + L.baseVar(k, base_var::kVel)), w(x + L.baseVar(k, base_var::kEulerRate));
    c += p.w_base_linear_rate * (v - impl_->v_ref).squaredNorm() + p.w_base_angular_rate * w.squaredNorm();
  }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L.feet[i];
    const double* b = x + f.offset;
    const int nf = f.stance1_force_nodes + f.stance2_force_nodes;
    for (int k = 0; k < nf; ++k) {
      const Eigen::Map<const Vec3> fv(b + foot_var::kForces + 6 * k), fd(b + foot_var::kForces + 6 * k + 3);
      c += p.w_force * fv.squaredNorm() + p.w_force_rate * fd.squaredNorm();
    }
    if (p.w_foothold != 0.0)
      for (int off : {foot_var::kStance1Pos, foot_var::kStance2Pos})
        c += p.w_foothold * L.terrain->footholdCost(b[off], b[off + 1]);
  }
  return c;
}

void TrajectoryProblem::costGradient(const double* x, double* grad) const {
  const ProblemLayout& L = *layout_;
  const PlannerParams& p = L.params;
  std::fill(grad, grad + L.num_variables, 0.0);
  for (int k = 0; k < L.num_base_nodes; ++k)
    for (int d = 0; d < 3; ++d) {
      const int iv = L.baseVar(k, base_var::kVel + d), iw = L.baseVar(k, base_var::kEulerRate + d);
      grad[iv] = 2.0 * p.w_base_linear_rate * (x[iv] - impl_->v_ref[d]);
      grad[iw] = 2.0 * p.w_base_angular_rate * x[iw];
    }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L.feet[i];
    const int nf = f.stance1_force_nodes + f.stance2_force_nodes;
    for (int k = 0; k < nf; ++k)
      for (int d = 0; d < 3; ++d) {
        const int iv = f.offset + foot_var::kForces + 6 * k + d;
        grad[iv] = 2.0 * p.w_force * x[iv];
        grad[iv + 3] = 2.0 * p.w_force_rate * x[iv + 3];
      }
    if (p.w_foothold != 0.0)
      for (int off : {foot_var::kStance1Pos, foot_var::kStance2Pos}) {
        const Vec2 gc = L.terrain->footholdCostGradient(x[f.offset + off], x[f.offset + off + 1]);
        grad[f.offset + off] += p.w_foothold * gc.x();
        grad[f.offset + off + 1] += p.w_foothold * gc.y();
      }
  }
}

// ---------------------------------------------------------------------------------------------
void TrajectoryProblem::Impl::evalAll(const double* x, double* g, JacWriter* w) const {
  const ProblemLayout& Ly = *L;
  const PlannerModel& model = Ly.model;
  const PlannerParams& params = Ly.params;
  const double grav = model.gravity;
  const bool jac = w != nullptr;
  const int last = Ly.num_base_nodes - 1;

  // Initial state: g = node0 - target (target may change between iterations; Jacobian constant).
  for (int c = 0; c < 12; ++c) {
    g[row_init_base + c] = x[Ly.baseVar(0, c)] - base_target[c];
    if (jac) w->put(row_init_base + c, Ly.baseVar(0, c), 1.0);
  }
  for (int i = 0; i < kNumFeet; ++i)
    for (int d = 0; d < 2; ++d) {
      const int r = row_init_feet + 2 * i + d, col = Ly.footVar(i, foot_var::kStance1Pos + d);
      g[r] = x[col] - foot_target[i][d];
      if (jac) w->put(r, col, 1.0);
    }

  // SE(2) goal (and rest) at the last base node.
  {
    const int cx = Ly.baseVar(last, base_var::kPos), cy = cx + 1, cyaw = Ly.baseVar(last, base_var::kEuler + 2);
    g[row_goal] = x[cx] - task_goal_x;
    g[row_goal + 1] = x[cy] - task_goal_y;
    g[row_goal + 2] = x[cyaw] - goal_yaw;
    if (jac) {
      w->put(row_goal, cx, 1.0);
      w->put(row_goal + 1, cy, 1.0);
      w->put(row_goal + 2, cyaw, 1.0);
    }
    if (num_goal == 9)
      for (int d = 0; d < 3; ++d) {
        const int cv = Ly.baseVar(last, base_var::kVel + d), cw = Ly.baseVar(last, base_var::kEulerRate + d);
        g[row_goal + 3 + d] = x[cv];
        g[row_goal + 6 + d] = x[cw];
        if (jac) {
          w->put(row_goal + 3 + d, cv, 1.0);
          w->put(row_goal + 6 + d, cw, 1.0);
        }
      }
  }

  // Base acceleration continuity at interior nodes.
  {
    const double dt = params.dt_base_poly;
    const spline::HermiteBasis bl = spline::hermiteBasis(dt, dt), br = spline::hermiteBasis(0.0, dt);
    for (int k = 1; k < last; ++k)
      for (int q = 0; q < 6; ++q) {
        const int r = row_acc + 6 * (k - 1) + q;
        const int vo = q < 3 ? base_var::kPos + q : base_var::kEuler + q - 3;
        const int dof = q < 3 ? base_var::kVel + q : base_var::kEulerRate + q - 3;
        const double xm = x[Ly.baseVar(k - 1, vo)], vm = x[Ly.baseVar(k - 1, dof)];
        const double xk = x[Ly.baseVar(k, vo)], vk = x[Ly.baseVar(k, dof)];
        const double xp = x[Ly.baseVar(k + 1, vo)], vp = x[Ly.baseVar(k + 1, dof)];
        g[r] = bl.acc.x0 * xm + bl.acc.v0 * vm + bl.acc.x1 * xk + bl.acc.v1 * vk -
               (br.acc.x0 * xk + br.acc.v0 * vk + br.acc.x1 * xp + br.acc.v1 * vp);
        if (jac) {
          w->put(r, Ly.baseVar(k - 1, vo), bl.acc.x0);
          w->put(r, Ly.baseVar(k - 1, dof), bl.acc.v0);
          w->put(r, Ly.baseVar(k, vo), bl.acc.x1 - br.acc.x0);
          w->put(r, Ly.baseVar(k, dof), bl.acc.v1 - br.acc.v0);
          w->put(r, Ly.baseVar(k + 1, vo), -br.acc.x1);
          w->put(r, Ly.baseVar(k + 1, dof), -br.acc.v1);
        }
      }
  }

  // SRBD dynamics, scaled by 1/m: r'' + g z - g sum f~ = 0, (I_w w' + w x I_w w)/m - g sum (p - r) x f~ = 0.
  for (size_t si = 0; si < dyn.size(); ++si) {
    const DynSample& smp = dyn[si];
    const int r0 = row_dyn + 6 * static_cast<int>(si);
    const spline::HermiteBasis b = spline::hermiteBasis(smp.s, params.dt_base_poly);
    const int n0 = smp.poly, n1 = smp.poly + 1;
    auto node3 = [&](int node, int comp) { return Eigen::Map<const Vec3>(x + Ly.baseVar(node, comp)); };
    const Vec3 r = b.pos.apply<Vec3>(node3(n0, base_var::kPos), node3(n0, base_var::kVel), node3(n1, base_var::kPos),
                                     node3(n1, base_var::kVel));
    const Vec3 rdd = b.acc.apply<Vec3>(node3(n0, base_var::kPos), node3(n0, base_var::kVel),
                                       node3(n1, base_var::kPos), node3(n1, base_var::kVel));
    const Vec3 th = b.pos.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                      node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    const Vec3 thd = b.vel.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                       node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    const Vec3 thdd = b.acc.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                        node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    Vec3 ang;
    Eigen::Matrix<double, 3, 9> Jang = Eigen::Matrix<double, 3, 9>::Zero();
    if (jac)
      angularMomentumRateJacobian(th, thd, thdd, model.inertia_base, &ang, &Jang);
    else
      ang = angularMomentumRate<double>(th, thd, thdd, model.inertia_base);
    ang /= model.mass;
    Jang /= model.mass;
    Vec3 lin = rdd + Vec3(0, 0, grav);
    Eigen::Matrix3d dang_dr = Eigen::Matrix3d::Zero();
    for (int i = 0; i < kNumFeet; ++i) {
      if (!smp.active[i]) continue;
      const FootLayout& f = Ly.feet[i];
      const double* pb = x + f.offset;
      f.motion.evaluate(pb, smp.t, &motion_eval[i], jac);
      f.force.evaluate(pb, smp.t, &force_eval[i], jac);
      const Vec3& p = motion_eval[i].pos;
      const Vec3& fo = force_eval[i].pos;
      lin -= grav * fo;
      ang -= grav * (p - r).cross(fo);
      if (jac) dang_dr -= grav * skew(fo);
    }
    for (int d = 0; d < 3; ++d) {
      g[r0 + d] = lin[d];
      g[r0 + 3 + d] = ang[d];
    }
    if (!jac) continue;
    // Base columns: nodes n0, n1, all 12 components; then the active feet's whole blocks.
    const double wx[2] = {b.pos.x0, b.pos.x1}, wv[2] = {b.pos.v0, b.pos.v1};
    const double vx[2] = {b.vel.x0, b.vel.x1}, vv[2] = {b.vel.v0, b.vel.v1};
    const double ax[2] = {b.acc.x0, b.acc.x1}, av[2] = {b.acc.v0, b.acc.v1};
    for (int d = 0; d < 3; ++d) {  // linear rows
      const int row = r0 + d;
      for (int e = 0; e < 2; ++e) {
        const int node = e == 0 ? n0 : n1;
        for (int c = 0; c < 12; ++c) {
          double v = 0.0;
          if (c == base_var::kPos + d) v = ax[e];
          if (c == base_var::kVel + d) v = av[e];
          w->put(row, Ly.baseVar(node, c), v);
        }
      }
      for (int i = 0; i < kNumFeet; ++i) {
        if (!smp.active[i]) continue;
        const FootLayout& f = Ly.feet[i];
        for (int l = 0; l < f.size; ++l) w->put(row, f.offset + l, -grav * force_eval[i].dpos(d, l));
      }
    }
    for (int d = 0; d < 3; ++d) {  // angular rows
      const int row = r0 + 3 + d;
      for (int e = 0; e < 2; ++e) {
        const int node = e == 0 ? n0 : n1;
        for (int c = 0; c < 12; ++c) {
          double v = 0.0;
          if (c < 3) v = dang_dr(d, c) * wx[e];
          else if (c < 6) v = dang_dr(d, c - 3) * wv[e];
          else if (c < 9) {
            const int j = c - 6;
            v = Jang(d, j) * wx[e] + Jang(d, 3 + j) * vx[e] + Jang(d, 6 + j) * ax[e];
          } else {
            const int j = c - 9;
            v = Jang(d, j) * wv[e] + Jang(d, 3 + j) * vv[e] + Jang(d, 6 + j) * av[e];
          }
          w->put(row, Ly.baseVar(node, c), v);
        }
      }
      for (int i = 0; i < kNumFeet; ++i) {
        if (!smp.active[i]) continue;
        const FootLayout& f = Ly.feet[i];
        const Eigen::Matrix3d Sf = grav * skew(force_eval[i].pos);
        const Eigen::Matrix3d Sp = -grav * skew(motion_eval[i].pos - r);
        for (int l = 0; l < f.size; ++l) {
          const double v = Sf.row(d).dot(motion_eval[i].dpos.col(l)) + Sp.row(d).dot(force_eval[i].dpos.col(l));
          w->put(row, f.offset + l, v);
        }
      }
    }
  }

  // Range of motion (superquadric about the nominal foot, base frame).
  for (size_t si = 0; si < rom.size(); ++si) {
    const RomSample& smp = rom[si];
    const int row = row_rom + static_cast<int>(si);
    const FootLayout& f = Ly.feet[smp.foot];
    const spline::HermiteBasis b = spline::hermiteBasis(smp.s, params.dt_base_poly);
    const int n0 = smp.poly, n1 = smp.poly + 1;
    auto node3 = [&](int node, int comp) { return Eigen::Map<const Vec3>(x + Ly.baseVar(node, comp)); };
    const Vec3 r = b.pos.apply<Vec3>(node3(n0, base_var::kPos), node3(n0, base_var::kVel), node3(n1, base_var::kPos),
                                     node3(n1, base_var::kVel));
    const Vec3 th = b.pos.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                      node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    PhaseSpline::Eval& me = motion_eval[smp.foot];
    f.motion.evaluate(x + f.offset, smp.t, &me, jac);
    const Mat3 R = euler::rotation<double>(th);
    const Vec3 rel = me.pos - r;
    const Vec3 u = R.transpose() * rel - model.nominal_foot[smp.foot];
    const Superquadric& sq = model.range_of_motion[smp.foot];
    double c = 0.0;
    Eigen::RowVector3d dc_du;
    for (int k = 0; k < 3; ++k) {
      const double a = sq.exponent[k], A = sq.scaling[k];
      const double q = std::abs(u[k]) / A;
      c += std::pow(q, a);
      dc_du[k] = a * std::pow(q, a - 1.0) / A * (u[k] < 0 ? -1.0 : 1.0);
    }
    g[row] = c;
    if (!jac) continue;
    const Eigen::RowVector3d dc_dp = dc_du * R.transpose();
    Eigen::RowVector3d dc_dth;
    for (int j = 0; j < 3; ++j) dc_dth[j] = dc_du.dot(euler::rotationDerivative(th, j).transpose() * rel);
    const double wx[2] = {b.pos.x0, b.pos.x1}, wv[2] = {b.pos.v0, b.pos.v1};
    for (int e = 0; e < 2; ++e) {
      const int node = e == 0 ? n0 : n1;
      for (int cc = 0; cc < 12; ++cc) {
        double v = 0.0;
        if (cc < 3) v = -dc_dp[cc] * wx[e];
        else if (cc < 6) v = -dc_dp[cc - 3] * wv[e];
        else if (cc < 9) v = dc_dth[cc - 6] * wx[e];
        else v = dc_dth[cc - 9] * wv[e];
        w->put(row, Ly.baseVar(node, cc), v);
      }
    }
    for (int l = 0; l < foot_var::kForces; ++l) w->put(row, f.offset + l, dc_dp.dot(me.dpos.col(l)));
  }

  // Stance feet on the terrain: P_z = h(P_xy) + radius.
  for (int i = 0; i < kNumFeet; ++i)
    for (int s = 0; s < 2; ++s) {
      const int row = row_terrain + 2 * i + s;
      const int col = Ly.footVar(i, s == 0 ? foot_var::kStance1Pos : foot_var::kStance2Pos);
      const double h = Ly.terrain->height(x[col], x[col + 1]);
      g[row] = x[col + 2] - h - model.foot_radius;
      if (jac) {
        const Vec2 gr = Ly.terrain->heightGradient(x[col], x[col + 1]);
        w->put(row, col, -gr.x());
        w->put(row, col + 1, -gr.y());
        w->put(row, col + 2, 1.0);
      }
    }

  // Swing clearance: the apex node, and the middle of each of the two swing polynomials.
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = Ly.feet[i];
    const double* pb = x + f.offset;
    const int r0 = row_clear + 3 * i;
    {
      const int col = f.offset + foot_var::kApexPos;
      const double h = Ly.terrain->height(x[col], x[col + 1]);
      g[r0] = x[col + 2] - h - model.foot_radius;
      if (jac) {
        const Vec2 gr = Ly.terrain->heightGradient(x[col], x[col + 1]);
        w->put(r0, col, -gr.x());
        w->put(r0, col + 1, -gr.y());
        w->put(r0, col + 2, 1.0);
      }
    }
    const double Tp = pb[foot_var::kSwingDuration] / 2.0;
    const Eigen::Map<const Vec3> P1(pb + foot_var::kStance1Pos), A(pb + foot_var::kApexPos),
        P2(pb + foot_var::kStance2Pos);
    const Vec3 vA(pb[foot_var::kApexVelXY], pb[foot_var::kApexVelXY + 1], 0.0);
    const Vec3 vT(0.0, 0.0, pb[foot_var::kTouchdownVz]);
    for (int half = 0; half < 2; ++half) {
      const int row = r0 + 1 + half;
      // Hermite at s = Tp/2: 0.5 x0 + Tp/8 v0 + 0.5 x1 - Tp/8 v1.
      const Vec3 mid = half == 0 ? Vec3(0.5 * P1 + 0.5 * A - Tp / 8.0 * vA) : Vec3(0.5 * A + 0.5 * P2 + Tp / 8.0 * (vA - vT));
      const double h = Ly.terrain->height(mid.x(), mid.y());
      g[row] = mid.z() - h - model.foot_radius;
      if (!jac) continue;
      const Vec2 gr = Ly.terrain->heightGradient(mid.x(), mid.y());
      const Eigen::RowVector3d dz(-gr.x(), -gr.y(), 1.0);  // d row / d mid
      // d mid / d local parameters 0..13
      Eigen::Matrix<double, 3, foot_var::kForces> D = Eigen::Matrix<double, 3, foot_var::kForces>::Zero();
      if (half == 0) {
        D.col(foot_var::kSwingDuration) = -vA / 16.0;
        D.block<3, 3>(0, foot_var::kStance1Pos) = 0.5 * Eigen::Matrix3d::Identity();
        D.block<3, 3>(0, foot_var::kApexPos) = 0.5 * Eigen::Matrix3d::Identity();
        D(0, foot_var::kApexVelXY) = -Tp / 8.0;
        D(1, foot_var::kApexVelXY + 1) = -Tp / 8.0;
      } else {
        D.col(foot_var::kSwingDuration) = (vA - vT) / 16.0;
        D.block<3, 3>(0, foot_var::kApexPos) = 0.5 * Eigen::Matrix3d::Identity();
        D.block<3, 3>(0, foot_var::kStance2Pos) = 0.5 * Eigen::Matrix3d::Identity();
        D(0, foot_var::kApexVelXY) = Tp / 8.0;
        D(1, foot_var::kApexVelXY + 1) = Tp / 8.0;
        D(2, foot_var::kTouchdownVz) = -Tp / 8.0;
      }
      for (int l = 0; l < foot_var::kForces; ++l) w->put(row, f.offset + l, dz.dot(D.col(l)));
    }
  }

  // Forces at their free nodes: unilateral (bounded) normal force and the friction pyramid about
  // the terrain normal at the stance foothold.
  {
    int node_row = row_force;
    for (int i = 0; i < kNumFeet; ++i) {
      const FootLayout& f = Ly.feet[i];
      const int nf = f.stance1_force_nodes + f.stance2_force_nodes;
      for (int k = 0; k < nf; ++k, node_row += 5) {
        const int pcol = f.offset + (k < f.stance1_force_nodes ? foot_var::kStance1Pos : foot_var::kStance2Pos);
        const int fcol = f.offset + foot_var::kForces + 6 * k;
        const Eigen::Map<const Vec3> fv(x + fcol);
        const TerrainFrame tf = terrainFrame(Ly.terrain->sample(x[pcol], x[pcol + 1]));
        const double fn = tf.n.dot(fv);
        const double mu = mu_pyr;
        const Vec3 dirs[4] = {tf.t1, -tf.t1, tf.t2, -tf.t2};
        g[node_row] = fn;
        for (int q = 0; q < 4; ++q) g[node_row + 1 + q] = dirs[q].dot(fv) - mu * fn;
        if (!jac) continue;
        for (int d = 0; d < 3; ++d) w->put(node_row, fcol + d, tf.n[d]);
        for (int e = 0; e < 2; ++e) w->put(node_row, pcol + e, tf.dn[e].dot(fv));
        for (int q = 0; q < 4; ++q) {
          const int row = node_row + 1 + q;
          const double sgn = (q % 2 == 0) ? 1.0 : -1.0;
          for (int d = 0; d < 3; ++d) w->put(row, fcol + d, dirs[q][d] - mu * tf.n[d]);
          for (int e = 0; e < 2; ++e) {
            const Vec3& dt = q < 2 ? tf.dt1[e] : tf.dt2[e];
            w->put(row, pcol + e, sgn * dt.dot(fv) - mu * tf.dn[e].dot(fv));
          }
        }
      }
    }
  }

  // Phase durations: the second stance lasts at least min_stance.
  for (int i = 0; i < kNumFeet; ++i) {
    const int row = row_dur + i;
    const int c1 = Ly.footVar(i, foot_var::kStance1Duration), c2 = Ly.footVar(i, foot_var::kSwingDuration);
    g[row] = x[c1] + x[c2];
    if (jac) {
      w->put(row, c1, 1.0);
      w->put(row, c2, 1.0);
    }
  }
}

}  // namespace stride::planner
