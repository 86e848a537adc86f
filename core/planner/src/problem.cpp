#include <stride/planner/problem.hpp>

#include <stride/planner/euler.hpp>
#include <stride/planner/solution.hpp>

#include "jac_writer.hpp"
#include "swing_path.hpp"

#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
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

// Value, gradient (exact, forward-mode dual numbers) and Hessian (central differences of that
// exact gradient, ~1e-8 relative) of a scalar function of N inputs. `fun` must return the plain
// scalar type: an AutoDiffScalar expression would refer to the lambda's dead locals.
template <int N, typename F>
void hessianOf(const F& fun, const Eigen::Matrix<double, N, 1>& z, double* value, Eigen::Matrix<double, N, 1>* grad,
               Eigen::Matrix<double, N, N>* hess) {
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
  auto gradientAt = [&](const Eigen::Matrix<double, N, 1>& p, double* v) {
    Eigen::Matrix<AD, N, 1> q;
    for (int k = 0; k < N; ++k) q[k] = AD(p[k], N, k);
    const AD r = fun(q);
    if (v) *v = r.value();
    return Eigen::Matrix<double, N, 1>(r.derivatives());
  };
  *grad = gradientAt(z, value);
  for (int k = 0; k < N; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(z[k]));
    Eigen::Matrix<double, N, 1> zp = z, zm = z;
    zp[k] += h;
    zm[k] -= h;
    hess->col(k) = (gradientAt(zp, nullptr) - gradientAt(zm, nullptr)) / (2.0 * h);
  }
  *hess = 0.5 * (*hess + hess->transpose()).eval();
}

// w . (R(theta)^T d) for z = (theta, d): its Hessian is the curvature part of the superquadric's.
template <typename T>
T rotatedDot(const Eigen::Matrix<T, 6, 1>& z, const Vec3& w) {
  const euler::V3<T> th = z.template head<3>();
  const euler::V3<T> d = z.template tail<3>();
  const euler::V3<T> u = euler::rotation<T>(th).transpose() * d;
  return T(w[0]) * u[0] + T(w[1]) * u[1] + T(w[2]) * u[2];
}

using detail::JacWriter;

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
    if (!finite3(hip[i])) fail(std::string("hip of ") + kFootNames[i] + " is not finite");
    if (!(leg_length[i] >= 0.0) || !std::isfinite(leg_length[i])) fail(std::string("leg_length of ") + kFootNames[i] + " must be >= 0");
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
  if (!(max_apex_height > apex_clearance)) fail("max_apex_height must be above apex_clearance");
  if (!(max_touchdown_speed >= 0.0)) fail("max_touchdown_speed must be >= 0");
  if (!(swing_path_margin >= 0.0)) fail("swing_path_margin must be >= 0");
  if (!(swing_path_activation >= 0.0)) fail("swing_path_activation must be >= 0");
  if (!(swing_path_max_vertical_acceleration > 0.0)) fail("swing_path_max_vertical_acceleration must be > 0");
  if (!(shank_knee_offset_xy >= 0.0) || !(shank_knee_offset_z >= 0.0) || !(shank_radius >= 0.0))
    fail("shank_knee_offset_xy, shank_knee_offset_z and shank_radius must be >= 0");
  if (force_polys_per_stance < 2) fail("force_polys_per_stance must be >= 2");
  if (!(max_pitch_roll > 0.0 && max_pitch_roll < 1.5)) fail("max_pitch_roll must be in (0, 1.5)");
  if (!(leg_reach >= 0.0 && leg_reach <= 1.5)) fail("leg_reach must be in [0, 1.5] (0: off)");
  if (!(foothold_keep_out >= 0.0 && foothold_keep_out <= 0.2)) fail("foothold_keep_out must be in [0, 0.2] m (0: off)");
  if (!(foothold_keep_out_riser >= 0.0 && foothold_keep_out_riser <= 3.0)) fail("foothold_keep_out_riser must be in [0, 3]");
  if (!(foothold_keep_out_cross >= 0.0 && foothold_keep_out_cross <= 0.2)) fail("foothold_keep_out_cross must be in [0, 0.2] m (0: off)");
}

void Task::validate(const PlannerModel& model, const PlannerParams& params) const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("Task: " + what); };
  if (!terrain) fail("no terrain");
  if (!std::isfinite(horizon) || horizon <= 0.0) fail("horizon must be > 0 (got " + std::to_string(horizon) + ")");
  if (horizon < 2.0 * params.dt_base_poly - 1e-9) fail("horizon shorter than two base polynomials");
  if (!finite3(start.position) || !finite3(start.euler) || !finite3(start.linear_velocity) ||
      !finite3(start.angular_velocity))
    fail("start base state has a non-finite value");
  if (params.leg_reach > 0.0)
    for (int i = 0; i < kNumFeet; ++i)
      if (!(model.leg_length[i] > 0.0)) fail(std::string("leg_reach is on but the model's leg_length of ") + kFootNames[i] + " is 0");
  if (std::abs(start.euler[0]) > params.max_pitch_roll || std::abs(start.euler[1]) > params.max_pitch_roll)
    fail("start roll/pitch beyond max_pitch_roll");
  if (!std::isfinite(goal.x) || !std::isfinite(goal.y) || !std::isfinite(goal.yaw)) fail("goal has a non-finite value");
  if (goal.pin_final_state) {
    if (goal.stop) fail("goal pins a final state and asks to stop: give one (stop = false with pin_final_state)");
    if (!std::isfinite(goal.z) || !std::isfinite(goal.roll) || !std::isfinite(goal.pitch) ||
        !finite3(goal.linear_velocity) || !finite3(goal.euler_rate))
      fail("goal's final state has a non-finite value");
    if (std::abs(goal.roll) > params.max_pitch_roll || std::abs(goal.pitch) > params.max_pitch_roll)
      fail("goal's final roll/pitch beyond max_pitch_roll");
    const double final_ground = terrain->height(goal.x, goal.y);
    if (!(goal.z > final_ground + model.foot_radius)) fail("goal's final base height is below the terrain");
  }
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

void moveLanding(const ProblemLayout& layout, int foot, const Vec3& P2, double* x) {
  double* b = x + layout.feet[static_cast<size_t>(foot)].offset;
  const Vec3 P1(b[foot_var::kStance1Pos], b[foot_var::kStance1Pos + 1], b[foot_var::kStance1Pos + 2]);
  const double lift = b[foot_var::kApexPos + 2] - std::max(P1.z(), b[foot_var::kStance2Pos + 2]);
  Vec3 apex = 0.5 * (P1 + P2);
  apex.z() = std::max(P1.z(), P2.z()) + lift;
  const Vec3 va = 1.5 * (P2 - P1) / b[foot_var::kSwingDuration];
  for (int d = 0; d < 3; ++d) {
    b[foot_var::kStance2Pos + d] = P2[d];
    b[foot_var::kApexPos + d] = apex[d];
  }
  b[foot_var::kApexVelXY] = va.x();
  b[foot_var::kApexVelXY + 1] = va.y();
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
    std::array<std::vector<int>, kNumFeet> force_cols, all_cols;  // local parameters that can move its rows
  };
  struct RomSample {
    int foot;
    double t;
    int poly;
    double s;
    std::vector<int> cols;
    bool reach = false;  // a leg-reach row (sphere about the hip), else the superquadric
  };
  std::vector<DynSample> dyn;
  std::vector<RomSample> rom;  // the superquadric's samples, then the leg-reach ones
  int num_rom_box = 0;
  std::array<Superquadric, kNumFeet> reach_shape;  // |u / (leg_reach L)|^2 summed: a sphere
  // What a range-of-motion or leg-reach row bounds: u = R^T (p - r) - centre, sum |u_k/A_k|^a_k.
  const Vec3& romCentre(const PlannerModel& m, const RomSample& smp) const {
    return smp.reach ? m.hip[smp.foot] : m.nominal_foot[smp.foot];
  }
  const Superquadric& romShape(const PlannerModel& m, const RomSample& smp) const {
    return smp.reach ? reach_shape[smp.foot] : m.range_of_motion[smp.foot];
  }
  int row_init_base = 0, row_init_feet = 0, row_goal = 0, num_goal = 0, row_acc = 0, row_dyn = 0, row_rom = 0,
      row_terrain = 0, row_clear = 0, row_force = 0, row_dur = 0, row_swing_path = 0, num_rows = 0;
  static constexpr int kKeepOutsPerFoot = 4;
  int row_keep_out = 0, num_keep_out_rows = 0;
  std::vector<FootholdKeepOut> keep_out_slots;  // slot k: foot k / kKeepOutsPerFoot; normal 0 when unused
  std::vector<FootholdKeepOut> keep_outs;        // the placed ones
  detail::SwingPathRows swing_path;
  std::vector<double> g_lo, g_hi, x_lo, x_hi;
  std::array<double, 12> base_target{};
  std::array<Vec2, kNumFeet> foot_target;
  double goal_yaw = 0.0, task_goal_x = 0.0, task_goal_y = 0.0;
  std::array<double, 9> final_state{};  // pinned z, roll, pitch, v, Euler rates (Goal::pin_final_state)
  Vec3 v_ref = Vec3::Zero();
  std::vector<double> z_ref;  // per base node
  std::array<Vec2, kNumFeet> p2_ref;  // nominal last footholds under the goal pose
  double force_scale = 0.0;  // m g
  double max_fn = 0.0;       // in units of m g
  double mu_pyr = 0.0;
  mutable std::array<PhaseSpline::Eval, kNumFeet> motion_eval, force_eval;
  mutable std::vector<double> g_scratch;
  // Dense Hessian accumulators (full symmetric storage), read through hess_src in pattern order.
  mutable Eigen::MatrixXd Hbb;                       // base x base
  mutable std::array<Eigen::MatrixXd, kNumFeet> Hff;  // foot block x foot block
  mutable std::array<Eigen::MatrixXd, kNumFeet> Hfb;  // foot block x base
  std::vector<const double*> hess_src;
  mutable std::array<Eigen::MatrixXd, kNumFeet> scratch_ff;                         // foot x foot
  mutable std::array<Eigen::Matrix<double, Eigen::Dynamic, 3>, kNumFeet> scratch_f3;  // foot x 3
  void hessAll(const double* x, double sigma, const double* lambda, bool with_constraints) const;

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
  I.final_state = {task.goal.z, task.goal.roll, task.goal.pitch,
                   task.goal.linear_velocity.x(), task.goal.linear_velocity.y(), task.goal.linear_velocity.z(),
                   task.goal.euler_rate.x(), task.goal.euler_rate.y(), task.goal.euler_rate.z()};
  I.v_ref = Vec3((task.goal.x - task.start.position.x()) / L->horizon,
                 (task.goal.y - task.start.position.y()) / L->horizon, 0.0);
  // Reference base height: from the start height to the nominal height over the goal's footholds.
  {
    const double c = std::cos(task.goal.yaw), sn = std::sin(task.goal.yaw);
    double ground = 0.0;
    for (int i = 0; i < kNumFeet; ++i) {
      const Vec3& nf = model.nominal_foot[i];
      ground += task.terrain->height(task.goal.x + c * nf.x() - sn * nf.y(), task.goal.y + sn * nf.x() + c * nf.y()) / kNumFeet;
    }
    for (int i = 0; i < kNumFeet; ++i) {
      const Vec3& nf = model.nominal_foot[i];
      I.p2_ref[i] = Vec2(task.goal.x + c * nf.x() - sn * nf.y(), task.goal.y + sn * nf.x() + c * nf.y());
    }
    const double z0 = task.start.position.z(), z1 = ground + model.nominal_height;
    for (int k = 0; k < L->num_base_nodes; ++k)
      I.z_ref.push_back(z0 + (z1 - z0) * static_cast<double>(k) / (L->num_base_nodes - 1));
  }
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
  I.num_rom_box = static_cast<int>(I.rom.size());
  if (params.leg_reach > 0.0) {
    for (int k = 0; k < I.num_rom_box; ++k) {
      Impl::RomSample s = I.rom[static_cast<size_t>(k)];
      s.reach = true;
      I.rom.push_back(s);
    }
    for (int i = 0; i < kNumFeet; ++i)
      I.reach_shape[i] = Superquadric{Vec3::Constant(params.leg_reach * model.leg_length[i]), Vec3::Constant(2.0)};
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
  I.num_goal = task.goal.pin_final_state ? 12 : (task.goal.stop ? 9 : 3);
  I.row_goal = group("goal", I.num_goal);
  I.row_acc = group("base_acceleration_continuity", 6 * (L->num_base_nodes - 2));
  I.row_dyn = group("dynamics", 6 * static_cast<int>(I.dyn.size()));
  I.row_rom = group("range_of_motion", I.num_rom_box);
  if (params.leg_reach > 0.0) group("leg_reach", static_cast<int>(I.rom.size()) - I.num_rom_box);
  I.row_terrain = group("stance_on_terrain", 2 * kNumFeet);
  I.row_clear = group("swing_clearance", 3 * kNumFeet);
  int num_force_nodes = 0;
  for (const auto& f : L->feet) num_force_nodes += f.stance1_force_nodes + f.stance2_force_nodes;
  I.row_force = group("force_friction", 5 * num_force_nodes);
  I.row_dur = group("phase_durations", kNumFeet);
  I.swing_path.build(*L, task, I.p2_ref);
  I.row_swing_path = group("swing_path", I.swing_path.numRows());
  if (params.foothold_keep_out > 0.0) {
    I.num_keep_out_rows = Impl::kKeepOutsPerFoot * kNumFeet;
    I.row_keep_out = group("foothold_keep_out", I.num_keep_out_rows);
    I.keep_out_slots.resize(static_cast<size_t>(I.num_keep_out_rows));
    for (int k = 0; k < I.num_keep_out_rows; ++k) I.keep_out_slots[static_cast<size_t>(k)].foot = k / Impl::kKeepOutsPerFoot;
  }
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
    // Feet with swing path rows bound their apex height there (over the footholds too).
    I.g_hi[I.row_clear + 3 * i] = I.swing_path.active(i) ? kInf : params.max_apex_height;
  }
  I.swing_path.bounds(I.g_lo.data() + I.row_swing_path, I.g_hi.data() + I.row_swing_path);
  for (int r = I.row_keep_out; r < I.row_keep_out + I.num_keep_out_rows; ++r) {
    I.g_lo[r] = -kInf;
    I.g_hi[r] = kInf;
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
  const double cycle = (1.0 - task.gait.cycle_factor) * L->horizon;
  const double nominal_swing = (1.0 - task.gait.duty_factor) * cycle;
  for (int i = 0; i < kNumFeet; ++i) {
    FootLayout& f = L->feet[i];
    const double elapsed = f.starts_in_swing ? 0.0 : task.feet[i].time_in_phase;
    const double window = L->horizon - f.t_start, room = window - params.min_stance;
    const double abs_lo1 = f.starts_in_swing ? params.min_stance : std::max(params.min_stance, elapsed + params.lift_off_margin);
    const double abs_hi1 = std::min(params.max_stance, room - params.min_swing);
    if (abs_lo1 + params.min_swing > room)
      throw std::invalid_argument(std::string("Task: no room for stance-swing-stance of foot ") + kFootNames[i]);
    // Nominal timing: lift off at offsets[i] * horizon (after the landing of a fixed swing).
    double lift = task.gait.offsets[i] * L->horizon;
    if (f.starts_in_swing) lift = std::max(lift, f.t_start + params.min_stance);
    double st1 = std::clamp(lift - f.t_start, abs_lo1, std::max(abs_lo1, abs_hi1));
    double sw = std::clamp(nominal_swing, params.min_swing, params.max_swing);
    if (st1 + sw > room) sw = std::max(params.min_swing, room - st1);
    if (st1 + sw > room) st1 = std::max(abs_lo1, room - sw);
    f.nominal_stance1 = st1;
    f.nominal_swing = sw;
    const double w = params.duration_window;
    double lo1 = std::max(abs_lo1, st1 - w), hi1 = std::max(lo1, std::min(abs_hi1, st1 + w));
    double lo2 = std::max(params.min_swing, sw - w), hi2 = std::max(lo2, std::min(params.max_swing, sw + w));
    // Every point of the box keeps the second stance >= min_stance, so no evaluation inside the
    // bounds ever meets a phase of negative length.
    if (hi1 + hi2 > room) hi1 = std::max(st1, room - hi2);
    if (hi1 + hi2 > room) hi2 = std::max(sw, room - hi1);
    const int c1 = f.offset + foot_var::kStance1Duration, c2 = f.offset + foot_var::kSwingDuration;
    I.x_lo[c1] = lo1;
    I.x_hi[c1] = hi1;
    I.x_lo[c2] = lo2;
    I.x_hi[c2] = hi2;
    I.x_lo[f.offset + foot_var::kTouchdownVz] = -params.max_touchdown_speed;
    I.x_hi[f.offset + foot_var::kTouchdownVz] = 0.0;
  }

  // Which local parameters can move each time-sampled row: the polynomials that may contain t
  // for some durations inside the bounds (phase starts and ends are linear in the durations, so
  // their extremes are at the corners of the duration box).
  auto reachable = [&](int i, const PhaseSpline& sp, double t) {
    const FootLayout& f = L->feet[i];
    const double lo1 = I.x_lo[f.offset + foot_var::kStance1Duration], hi1 = I.x_hi[f.offset + foot_var::kStance1Duration];
    const double lo2 = I.x_lo[f.offset + foot_var::kSwingDuration], hi2 = I.x_hi[f.offset + foot_var::kSwingDuration];
    std::vector<char> use(f.size, 0);
    use[foot_var::kStance1Duration] = use[foot_var::kSwingDuration] = 1;
    const double W = L->horizon - f.t_start;
    for (int j = 0; j < sp.numPhases(); ++j) {
      const int n = static_cast<int>(sp.phase(j).polys.size());
      for (int k = 0; k < n; ++k) {
        double smin = kInf, emax = -kInf;
        for (double T1 : {lo1, hi1})
          for (double T2 : {lo2, hi2}) {
            const double start = f.t_start + (j >= 1 ? T1 : 0.0) + (j >= 2 ? T2 : 0.0);
            const double dur = j == 0 ? T1 : (j == 1 ? T2 : W - T1 - T2);
            smin = std::min(smin, start + k * dur / n);
            emax = std::max(emax, start + (k + 1) * dur / n);
          }
        if (t < smin - 1e-9 || t > emax + 1e-9) continue;
        for (int node : sp.phase(j).polys[static_cast<size_t>(k)]) {
          const SplineNode& node_ref = sp.node(node);
          for (int d = 0; d < 3; ++d) {
            if (node_ref.value_param[d] >= 0) use[node_ref.value_param[d]] = 1;
            if (node_ref.deriv_param[d] >= 0) use[node_ref.deriv_param[d]] = 1;
          }
        }
      }
    }
    return use;
  };
  auto toList = [](const std::vector<char>& use) {
    std::vector<int> l;
    for (size_t k = 0; k < use.size(); ++k)
      if (use[k]) l.push_back(static_cast<int>(k));
    return l;
  };
  for (auto& smp : I.dyn)
    for (int i = 0; i < kNumFeet; ++i) {
      if (!smp.active[i]) continue;
      const auto uf = reachable(i, L->feet[i].force, smp.t);
      auto ua = reachable(i, L->feet[i].motion, smp.t);
      for (size_t k = 0; k < ua.size(); ++k) ua[k] = static_cast<char>(ua[k] | uf[k]);
      smp.force_cols[i] = toList(uf);
      smp.all_cols[i] = toList(ua);
    }
  for (auto& smp : I.rom) smp.cols = toList(reachable(smp.foot, L->feet[smp.foot].motion, smp.t));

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

  // Hessian pattern (lower triangle, global row >= col).
  const int NB = L->num_base_nodes * base_var::kStride;
  I.Hbb.setZero(NB, NB);
  for (int i = 0; i < kNumFeet; ++i) {
    I.Hff[i].setZero(L->feet[i].size, L->feet[i].size);
    I.Hfb[i].setZero(L->feet[i].size, NB);
    I.scratch_ff[i].setZero(L->feet[i].size, L->feet[i].size);
    I.scratch_f3[i].setZero(L->feet[i].size, 3);
  }
  auto addEntry = [&](int r, int c, const double* src) {
    hess_rows_.push_back(r);
    hess_cols_.push_back(c);
    I.hess_src.push_back(src);
  };
  for (int r = 0; r < NB; ++r)
    for (int c = 0; c <= r; ++c)
      if (r / base_var::kStride - c / base_var::kStride <= 1) addEntry(r, c, &I.Hbb(r, c));
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = L->feet[i];
    std::vector<char> use(static_cast<size_t>(f.size) * NB, 0);
    auto mark = [&](const std::vector<int>& locals, int node, int c_begin, int c_end) {
      for (int l : locals)
        for (int c = c_begin; c < c_end; ++c) use[static_cast<size_t>(l) * NB + L->baseVar(node, c)] = 1;
    };
    for (const auto& smp : I.dyn) {
      if (!smp.active[i]) continue;
      for (int e = 0; e < 2; ++e) mark(smp.force_cols[i], smp.poly + e, 0, 6);
    }
    for (const auto& smp : I.rom) {
      if (smp.foot != i) continue;
      for (int e = 0; e < 2; ++e) mark(smp.cols, smp.poly + e, 0, 12);
    }
    for (int a = 0; a < f.size; ++a)
      for (int c = 0; c < NB; ++c)
        if (use[static_cast<size_t>(a) * NB + c]) addEntry(f.offset + a, c, &I.Hfb[i](a, c));
    for (int a = 0; a < f.size; ++a)
      for (int b = 0; b <= a; ++b)
        if (b < foot_var::kForces || a == b) addEntry(f.offset + a, f.offset + b, &I.Hff[i](a, b));
  }
}

void TrajectoryProblem::hessianValues(const double* x, double obj_factor, const double* lambda, double* values,
                                      bool with_constraints) const {
  impl_->hessAll(x, obj_factor, lambda, with_constraints);
  const auto& src = impl_->hess_src;
  for (size_t k = 0; k < src.size(); ++k) values[k] = *src[k];
}

void TrajectoryProblem::variableBounds(double* lower, double* upper) const {
  std::copy(impl_->x_lo.begin(), impl_->x_lo.end(), lower);
  std::copy(impl_->x_hi.begin(), impl_->x_hi.end(), upper);
}

void TrajectoryProblem::constraintBounds(double* lower, double* upper) const {
  std::copy(impl_->g_lo.begin(), impl_->g_lo.end(), lower);
  std::copy(impl_->g_hi.begin(), impl_->g_hi.end(), upper);
}

namespace {

// Height steps of at least kEdgeStep across 2 cm (the edge check of the SIL report counts 1 cm
// steps; the perceived map's noise is ~2 mm) are edges.
constexpr double kEdgeStep = 0.015, kEdgeHalfWidth = 0.01, kEdgeProbe = 0.005, kEdgeRange = 0.25, kEdgeSide = 0.05;

bool isEdgeAt(const terrain::Terrain& ter, const Vec2& q, const Vec2& dir) {
  const Vec2 a = q - kEdgeHalfWidth * dir, b = q + kEdgeHalfWidth * dir;
  return std::abs(ter.height(b.x(), b.y()) - ter.height(a.x(), a.y())) >= kEdgeStep;
}

// The first edge from `from` along dir within [s_lo, s_hi] (s the distance along dir): the middle of
// the first run of edge probes.
std::optional<double> firstEdge(const terrain::Terrain& ter, const Vec2& from, const Vec2& dir, double s_lo, double s_hi) {
  const int n = static_cast<int>(std::floor((s_hi - s_lo) / kEdgeProbe + 1e-9));
  for (int k = 0; k <= n; ++k) {
    const double s = s_lo + k * kEdgeProbe;
    if (!isEdgeAt(ter, from + s * dir, dir)) continue;
    int e = k;
    while (e + 1 <= n && isEdgeAt(ter, from + (s_lo + (e + 1) * kEdgeProbe) * dir, dir)) ++e;
    return s_lo + 0.5 * (k + e) * kEdgeProbe;
  }
  return std::nullopt;
}

}  // namespace

const std::vector<FootholdKeepOut>& TrajectoryProblem::placeFootholdKeepOuts(const double* x) {
  Impl& I = *impl_;
  I.keep_outs.clear();
  for (auto& slot : I.keep_out_slots) {
    slot.normal = Vec2::Zero();
    slot.offset = 0.0;
  }
  for (int r = I.row_keep_out; r < I.row_keep_out + I.num_keep_out_rows; ++r) I.g_lo[static_cast<size_t>(r)] = -kInf;
  if (I.num_keep_out_rows == 0) return I.keep_outs;
  const ProblemLayout& Ly = *layout_;
  const terrain::Terrain& ter = *Ly.terrain;
  const double margin = Ly.params.foothold_keep_out;
  const double yaw = task_.start.euler[2];
  const Vec2 heading(std::cos(yaw), std::sin(yaw)), lateral(-std::sin(yaw), std::cos(yaw));
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = Ly.feet[static_cast<size_t>(i)];
    const double t_td = f.t_start + x[Ly.footVar(i, foot_var::kStance1Duration)] + x[Ly.footVar(i, foot_var::kSwingDuration)];
    // A landing due within 50 ms is where the swing already goes.
    if (!(t_td > 0.05 && t_td < Ly.horizon)) continue;
    const int col = Ly.footVar(i, foot_var::kStance2Pos);
    const Vec2 p(x[col], x[col + 1]);
    int used = 0;
    for (const bool along : {true, false}) {
      const Vec2 dir = along ? heading : lateral;
      const Vec2 side(-dir.y(), dir.x());
      std::optional<double> ahead = firstEdge(ter, p, dir, 0.0, kEdgeRange);
      std::optional<double> behind = firstEdge(ter, p, -dir, kEdgeProbe, kEdgeRange);
      // Two edges closer than the foot can keep from both: only the nearer one.
      if (ahead && behind && *ahead + *behind < 2.0 * margin + 0.02) (*ahead <= *behind ? behind : ahead).reset();
      // (A riser's larger margin is not checked against the other edge: where both cannot hold,
      // the solve ends with a violated keep-out row, judged by the MPC's acceptance limits.)
      for (int sign : {1, -1}) {
        const std::optional<double>& s = sign > 0 ? ahead : behind;
        if (!s || used == Impl::kKeepOutsPerFoot) continue;
        const Vec2 d = static_cast<double>(sign) * dir;
        const Vec2 q = p + *s * d;
        // The edge's direction from the same edge found on two lines beside this one; the
        // probing direction where it is not found there (the edge ends).
        Vec2 normal = d;
        const auto plus = firstEdge(ter, p + kEdgeSide * side, d, std::max(0.0, *s - kEdgeSide), *s + kEdgeSide);
        const auto minus = firstEdge(ter, p - kEdgeSide * side, d, std::max(0.0, *s - kEdgeSide), *s + kEdgeSide);
        if (plus && minus) {
          const Vec2 t = (p + kEdgeSide * side + *plus * d) - (p - kEdgeSide * side + *minus * d);
          normal = Vec2(-t.y(), t.x()).normalized();
        }
        if (normal.dot(d) > 0.0) normal = -normal;  // towards the foothold's side: it found the edge along d
        double keep = margin;
        const bool knee_side = along && ((i >= 2) == (sign > 0));  // hind knees ahead, front knees behind
        if (knee_side && Ly.params.foothold_keep_out_riser > 0.0) {
          const Vec2 far = q + 0.03 * d, near = q - 0.03 * d;
          const double rise = ter.height(far.x(), far.y()) - ter.height(near.x(), near.y());
          if (rise > 0.0) keep = std::max(keep, Ly.params.foothold_keep_out_riser * rise + Ly.params.shank_radius);
        }
        FootholdKeepOut& slot = I.keep_out_slots[static_cast<size_t>(i * Impl::kKeepOutsPerFoot + used)];
        slot.normal = normal;
        slot.offset = normal.dot(q) + keep;
        slot.edge_point = q;
        I.g_lo[static_cast<size_t>(I.row_keep_out + i * Impl::kKeepOutsPerFoot + used)] = slot.offset;
        I.keep_outs.push_back(slot);
        ++used;
      }
    }
  }
  return I.keep_outs;
}

int TrajectoryProblem::crossPinnedFootholds(double* x) const {
  const ProblemLayout& Ly = *layout_;
  const double in_place = Ly.params.foothold_keep_out_cross;
  if (!(in_place > 0.0) || !(Ly.params.foothold_keep_out > 0.0)) return 0;
  const terrain::Terrain& ter = *Ly.terrain;
  const double yaw = task_.start.euler[2];
  const Vec2 heading(std::cos(yaw), std::sin(yaw));
  int moved = 0;
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = Ly.feet[static_cast<size_t>(i)];
    double* b = x + f.offset;
    const double sw = b[foot_var::kSwingDuration];
    const double t_td = f.t_start + b[foot_var::kStance1Duration] + sw;
    if (!(t_td > 0.05 && t_td < Ly.horizon)) continue;
    const Vec2 p1(b[foot_var::kStance1Pos], b[foot_var::kStance1Pos + 1]), p2(b[foot_var::kStance2Pos], b[foot_var::kStance2Pos + 1]);
    if ((p2 - p1).norm() > in_place) continue;
    const std::optional<double> ahead = firstEdge(ter, p2, heading, 0.0, kEdgeRange);
    if (!ahead) continue;
    const double step = *ahead + Ly.params.foothold_keep_out + 0.02;
    // Only towards the goal: where the foot stands at the goal pose is at least that far ahead
    // (a robot stopping before an edge steps in place there and stays).
    if (heading.dot(impl_->p2_ref[static_cast<size_t>(i)] - p2) < step) continue;
    const Vec2 q = p2 + step * heading;
    moveLanding(Ly, i, Vec3(q.x(), q.y(), ter.height(q.x(), q.y()) + Ly.model.foot_radius), x);
    ++moved;
  }
  return moved;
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

int TrajectoryProblem::worstRow(const double* x, double* worst, std::string* group) const {
  std::vector<double> g(num_rows_);
  constraints(x, g.data());
  *worst = 0.0;
  int worst_row = -1;
  for (int r = 0; r < num_rows_; ++r) {
    const double v = std::max({impl_->g_lo[r] - g[r], g[r] - impl_->g_hi[r], 0.0});
    if (v > *worst) {
      *worst = v;
      worst_row = r;
    }
  }
  if (group) {
    *group = "";
    for (const auto& gr : groups_)
      if (worst_row >= gr.begin && worst_row < gr.begin + gr.count) *group = gr.name;
  }
  return worst_row;
}

double TrajectoryProblem::maxViolation(const double* x, std::string* group) const {
  double worst = 0.0;
  worstRow(x, &worst, group);
  return worst;
}

std::string TrajectoryProblem::describeWorstViolation(const double* x, double* worst_out, std::string* group_out) const {
  double worst = 0.0;
  std::string name;
  const int worst_row = worstRow(x, &worst, &name);
  if (worst_out) *worst_out = worst;
  if (group_out) *group_out = name;
  if (worst_row < 0) return "feasible";
  int offset = 0;
  for (const auto& gr : groups_)
    if (worst_row >= gr.begin && worst_row < gr.begin + gr.count) offset = worst_row - gr.begin;
  char buf[160];
  const int rom_index = name == "leg_reach" ? impl_->num_rom_box + offset : offset;
  if ((name == "range_of_motion" || name == "leg_reach") && rom_index < static_cast<int>(impl_->rom.size())) {
    const auto& smp = impl_->rom[static_cast<size_t>(rom_index)];
    // The foot's offset from its nominal place (the hip for leg_reach), base frame.
    const Solution sol(layout_, std::vector<double>(x, x + layout_->num_variables));
    const PlanSample ps = sol.sample(smp.t);
    const Vec3 u = euler::rotation<double>(ps.base_euler).transpose() * (ps.foot_position[smp.foot] - ps.base_position) -
                   impl_->romCentre(layout_->model, smp);
    const Vec3& pf = ps.foot_position[smp.foot];
    std::snprintf(buf, sizeof buf, "%s %s t=%.3f s: %.4g, offset (%.3f %.3f %.3f) m; foot (%.3f %.3f %.3f) %s, base (%.3f %.3f %.3f)",
                  name.c_str(), kFootNames[smp.foot], smp.t, worst, u.x(), u.y(), u.z(), pf.x(), pf.y(), pf.z(),
                  ps.contact[smp.foot] ? "stance" : "swing", ps.base_position.x(), ps.base_position.y(), ps.base_position.z());
  } else {
    std::snprintf(buf, sizeof buf, "%s row %d: %.4g", name.c_str(), offset, worst);
  }
  return buf;
}

double TrajectoryProblem::relativeViolation(const double* x, const std::vector<std::pair<std::string, double>>& group_limits,
                                            double default_limit, std::string* group, double* violation) const {
  std::vector<double> g(num_rows_);
  constraints(x, g.data());
  double worst = 0.0, worst_abs = 0.0;
  const RowGroup* worst_group = nullptr;
  for (const RowGroup& gr : groups_) {
    double limit = default_limit;
    for (const auto& [name, l] : group_limits)
      if (name == gr.name) limit = l;
    for (int r = gr.begin; r < gr.begin + gr.count; ++r) {
      const double v = std::max({impl_->g_lo[r] - g[r], g[r] - impl_->g_hi[r], 0.0});
      const double rel = std::isfinite(v) ? v / limit : std::numeric_limits<double>::infinity();
      if (rel > worst || !std::isfinite(rel)) {
        worst = rel;
        worst_abs = v;
        worst_group = &gr;
        if (!std::isfinite(rel)) break;
      }
    }
  }
  if (group) *group = worst_group ? worst_group->name : "";
  if (violation) *violation = worst_abs;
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
    const double dz = x[L.baseVar(k, base_var::kPos + 2)] - impl_->z_ref[k];
    const double roll = x[L.baseVar(k, base_var::kEuler)], pitch = x[L.baseVar(k, base_var::kEuler + 1)];
    c += p.w_base_height * dz * dz + p.w_base_attitude * (roll * roll + pitch * pitch);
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
    c += p.w_foothold_nominal * (Vec2(b[foot_var::kStance2Pos], b[foot_var::kStance2Pos + 1]) - impl_->p2_ref[i]).squaredNorm();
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
  for (int k = 0; k < L.num_base_nodes; ++k) {
    const int iz = L.baseVar(k, base_var::kPos + 2), ir = L.baseVar(k, base_var::kEuler);
    grad[iz] = 2.0 * p.w_base_height * (x[iz] - impl_->z_ref[k]);
    grad[ir] = 2.0 * p.w_base_attitude * x[ir];
    grad[ir + 1] = 2.0 * p.w_base_attitude * x[ir + 1];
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
    for (int d = 0; d < 2; ++d) {
      const int ip = f.offset + foot_var::kStance2Pos + d;
      grad[ip] += 2.0 * p.w_foothold_nominal * (x[ip] - impl_->p2_ref[i][d]);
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
    if (num_goal == 12) {
      // The rest of the final state: z, roll, pitch, then linear velocity and Euler rates.
      const int cols[9] = {Ly.baseVar(last, base_var::kPos + 2),      Ly.baseVar(last, base_var::kEuler),
                           Ly.baseVar(last, base_var::kEuler + 1),    Ly.baseVar(last, base_var::kVel),
                           Ly.baseVar(last, base_var::kVel + 1),      Ly.baseVar(last, base_var::kVel + 2),
                           Ly.baseVar(last, base_var::kEulerRate),    Ly.baseVar(last, base_var::kEulerRate + 1),
                           Ly.baseVar(last, base_var::kEulerRate + 2)};
      for (int q = 0; q < 9; ++q) {
        g[row_goal + 3 + q] = x[cols[q]] - final_state[q];
        if (jac) w->put(row_goal + 3 + q, cols[q], 1.0);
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
        for (int l : smp.force_cols[i]) w->put(row, f.offset + l, -grav * force_eval[i].dpos(d, l));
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
        for (int l : smp.all_cols[i]) {
          const double v = Sf.row(d).dot(motion_eval[i].dpos.col(l)) + Sp.row(d).dot(force_eval[i].dpos.col(l));
          w->put(row, f.offset + l, v);
        }
      }
    }
  }

  // Range of motion (superquadric about the nominal foot, base frame), then the leg reach (sphere
  // about the hip).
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
    const Vec3 u = R.transpose() * rel - romCentre(model, smp);
    const Superquadric& sq = romShape(model, smp);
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
    for (int l : smp.cols) w->put(row, f.offset + l, dc_dp.dot(me.dpos.col(l)));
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
  swing_path.eval(Ly, x, row_swing_path, g, w);

  // Foothold keep-outs: n . P2_xy (bounded below once placed; free rows until then).
  for (int k = 0; k < num_keep_out_rows; ++k) {
    const FootholdKeepOut& ko = keep_out_slots[static_cast<size_t>(k)];
    const int row = row_keep_out + k;
    const int col = Ly.footVar(ko.foot, foot_var::kStance2Pos);
    g[row] = ko.normal.x() * x[col] + ko.normal.y() * x[col + 1];
    if (jac) {
      w->put(row, col, ko.normal.x());
      w->put(row, col + 1, ko.normal.y());
    }
  }
}


// ---------------------------------------------------------------------------------------------
void TrajectoryProblem::Impl::hessAll(const double* x, double sigma, const double* lam, bool with_constraints) const {
  const ProblemLayout& Ly = *L;
  const PlannerModel& model = Ly.model;
  const PlannerParams& params = Ly.params;
  const double grav = model.gravity;
  Hbb.setZero();
  for (int i = 0; i < kNumFeet; ++i) {
    Hff[i].setZero();
    Hfb[i].setZero();
  }

  // Cost.
  for (int k = 0; k < Ly.num_base_nodes; ++k)
    for (int d = 0; d < 3; ++d) {
      const int iv = Ly.baseVar(k, base_var::kVel + d), iw = Ly.baseVar(k, base_var::kEulerRate + d);
      Hbb(iv, iv) += 2.0 * sigma * params.w_base_linear_rate;
      Hbb(iw, iw) += 2.0 * sigma * params.w_base_angular_rate;
    }
  for (int k = 0; k < Ly.num_base_nodes; ++k) {
    const int iz = Ly.baseVar(k, base_var::kPos + 2), ir = Ly.baseVar(k, base_var::kEuler);
    Hbb(iz, iz) += 2.0 * sigma * params.w_base_height;
    Hbb(ir, ir) += 2.0 * sigma * params.w_base_attitude;
    Hbb(ir + 1, ir + 1) += 2.0 * sigma * params.w_base_attitude;
  }
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = Ly.feet[i];
    const int nf = f.stance1_force_nodes + f.stance2_force_nodes;
    for (int k = 0; k < nf; ++k)
      for (int d = 0; d < 3; ++d) {
        const int l = foot_var::kForces + 6 * k + d;
        Hff[i](l, l) += 2.0 * sigma * params.w_force;
        Hff[i](l + 3, l + 3) += 2.0 * sigma * params.w_force_rate;
      }
    for (int d = 0; d < 2; ++d)
      Hff[i](foot_var::kStance2Pos + d, foot_var::kStance2Pos + d) += 2.0 * sigma * params.w_foothold_nominal;
    if (params.w_foothold != 0.0)
      for (int off : {foot_var::kStance1Pos, foot_var::kStance2Pos}) {
        // Curvature of the foothold cost: central differences of its analytic gradient.
        const double px = x[f.offset + off], py = x[f.offset + off + 1], h = 1e-6;
        Eigen::Matrix2d Hc;
        Hc.col(0) = (Ly.terrain->footholdCostGradient(px + h, py) - Ly.terrain->footholdCostGradient(px - h, py)) / (2 * h);
        Hc.col(1) = (Ly.terrain->footholdCostGradient(px, py + h) - Ly.terrain->footholdCostGradient(px, py - h)) / (2 * h);
        Hff[i].block<2, 2>(off, off) += sigma * params.w_foothold * 0.5 * (Hc + Hc.transpose());
      }
  }

  if (!with_constraints) return;

  // Base-local (24 = nodes k, k+1 x 12 components) helpers.
  using Mat24 = Eigen::Matrix<double, 24, 24>;
  auto addBase = [&](int poly, const Mat24& Hl) {
    const int o = Ly.baseVar(poly, 0);
    Hbb.block<24, 24>(o, o) += Hl;
  };

  // SRBD dynamics.
  for (size_t si = 0; si < dyn.size(); ++si) {
    const DynSample& smp = dyn[si];
    const int r0 = row_dyn + 6 * static_cast<int>(si);
    const Vec3 lam_l(lam[r0], lam[r0 + 1], lam[r0 + 2]), lam_a(lam[r0 + 3], lam[r0 + 4], lam[r0 + 5]);
    const spline::HermiteBasis b = spline::hermiteBasis(smp.s, params.dt_base_poly);
    const int n0 = smp.poly, n1 = smp.poly + 1;
    auto node3 = [&](int node, int comp) { return Eigen::Map<const Vec3>(x + Ly.baseVar(node, comp)); };
    const Vec3 r = b.pos.apply<Vec3>(node3(n0, base_var::kPos), node3(n0, base_var::kVel), node3(n1, base_var::kPos),
                                     node3(n1, base_var::kVel));
    Eigen::Matrix<double, 9, 1> z;
    z.segment<3>(0) = b.pos.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                        node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    z.segment<3>(3) = b.vel.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                        node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    z.segment<3>(6) = b.acc.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                        node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    // (a) lam_a . K(theta, dtheta, ddtheta) / m.
    double phi;
    Eigen::Matrix<double, 9, 1> gphi;
    Eigen::Matrix<double, 9, 9> Hphi;
    const Mat3& Ib = model.inertia_base;
    const double inv_m = 1.0 / model.mass;
    hessianOf<9>(
        [&](const auto& q) -> typename std::decay_t<decltype(q)>::Scalar {  // a plain scalar, not an expression
          using T = typename std::decay_t<decltype(q)>::Scalar;
          const euler::V3<T> k = angularMomentumRate<T>(q.template segment<3>(0), q.template segment<3>(3),
                                                        q.template segment<3>(6), Ib);
          return T(lam_a[0] * inv_m) * k[0] + T(lam_a[1] * inv_m) * k[1] + T(lam_a[2] * inv_m) * k[2];
        },
        z, &phi, &gphi, &Hphi);
    Eigen::Matrix<double, 9, 24> B = Eigen::Matrix<double, 9, 24>::Zero();
    const double wq[3][2][2] = {{{b.pos.x0, b.pos.v0}, {b.pos.x1, b.pos.v1}},
                                {{b.vel.x0, b.vel.v0}, {b.vel.x1, b.vel.v1}},
                                {{b.acc.x0, b.acc.v0}, {b.acc.x1, b.acc.v1}}};
    for (int q = 0; q < 3; ++q)
      for (int e = 0; e < 2; ++e)
        for (int j = 0; j < 3; ++j) {
          B(3 * q + j, 12 * e + base_var::kEuler + j) = wq[q][e][0];
          B(3 * q + j, 12 * e + base_var::kEulerRate + j) = wq[q][e][1];
        }
    addBase(smp.poly, B.transpose() * Hphi * B);
    // r(t) w.r.t. base-local components.
    Eigen::Matrix<double, 3, 24> Jr = Eigen::Matrix<double, 3, 24>::Zero();
    for (int e = 0; e < 2; ++e)
      for (int d = 0; d < 3; ++d) {
        Jr(d, 12 * e + base_var::kPos + d) = wq[0][e][0];
        Jr(d, 12 * e + base_var::kVel + d) = wq[0][e][1];
      }
    const Eigen::Matrix3d C = grav * skew(lam_a);  // -g lam.((p - r) x f) = (p - r)^T C f
    for (int i = 0; i < kNumFeet; ++i) {
      if (!smp.active[i]) continue;
      const FootLayout& f = Ly.feet[i];
      const double* pb = x + f.offset;
      PhaseSpline::Eval& me = motion_eval[i];
      PhaseSpline::Eval& fe = force_eval[i];
      f.motion.evaluate(pb, smp.t, &me, true);
      f.force.evaluate(pb, smp.t, &fe, true);
      const Vec3 a = me.pos - r;
      const Vec3 w_f = -grav * (lam_l + lam_a.cross(a));
      const Vec3 w_p = -grav * fe.pos.cross(lam_a);
      f.force.addWeightedHessian(pb, smp.t, w_f, &Hff[i]);
      f.motion.addWeightedHessian(pb, smp.t, w_p, &Hff[i]);
      Eigen::Matrix<double, Eigen::Dynamic, 3>& PC = scratch_f3[i];
      Eigen::MatrixXd& M = scratch_ff[i];
      PC.noalias() = me.dpos.transpose() * C;
      M.noalias() = PC * fe.dpos;  // J_p^T C J_f
      Hff[i] += M;
      Hff[i] += M.transpose();
      PC.noalias() = fe.dpos.transpose() * C.transpose();
      const int o = Ly.baseVar(smp.poly, 0);
      Hfb[i].middleCols<24>(o).noalias() -= PC * Jr;
    }
  }

  // Range of motion.
  for (size_t si = 0; si < rom.size(); ++si) {
    const RomSample& smp = rom[si];
    const double mu = lam[row_rom + static_cast<int>(si)];
    const FootLayout& f = Ly.feet[smp.foot];
    const spline::HermiteBasis b = spline::hermiteBasis(smp.s, params.dt_base_poly);
    const int n0 = smp.poly, n1 = smp.poly + 1;
    auto node3 = [&](int node, int comp) { return Eigen::Map<const Vec3>(x + Ly.baseVar(node, comp)); };
    const Vec3 r = b.pos.apply<Vec3>(node3(n0, base_var::kPos), node3(n0, base_var::kVel), node3(n1, base_var::kPos),
                                     node3(n1, base_var::kVel));
    const Vec3 th = b.pos.apply<Vec3>(node3(n0, base_var::kEuler), node3(n0, base_var::kEulerRate),
                                      node3(n1, base_var::kEuler), node3(n1, base_var::kEulerRate));
    PhaseSpline::Eval& me = motion_eval[smp.foot];
    f.motion.evaluate(x + f.offset, smp.t, &me, true);
    // c = sum_k |u_k / A_k|^a_k, u = R^T d - nominal, d = p - r. Hessian in z = (theta, d):
    // Ju^T diag(c'') Ju + sum_k c'_k Hess(u_k).
    const Vec3 dvec = me.pos - r;
    const Mat3 R = euler::rotation<double>(th);
    const Vec3 u = R.transpose() * dvec - romCentre(model, smp);
    const Superquadric& sq = romShape(model, smp);
    Vec3 c1, c2;
    for (int k = 0; k < 3; ++k) {
      const double a = sq.exponent[k], A = sq.scaling[k], q = std::abs(u[k]) / A;
      c1[k] = a * std::pow(q, a - 1.0) / A * (u[k] < 0 ? -1.0 : 1.0);
      c2[k] = a * (a - 1.0) * std::pow(q, a - 2.0) / (A * A);
    }
    Eigen::Matrix<double, 3, 6> Ju;
    for (int j = 0; j < 3; ++j) Ju.col(j) = euler::rotationDerivative(th, j).transpose() * dvec;
    Ju.rightCols<3>() = R.transpose();
    Eigen::Matrix<double, 6, 1> z;
    z << th, dvec;
    double psi;
    Eigen::Matrix<double, 6, 1> gpsi;
    Eigen::Matrix<double, 6, 6> Hpsi;
    hessianOf<6>([&](const auto& q) -> typename std::decay_t<decltype(q)>::Scalar { return rotatedDot(q, c1); }, z,
                 &psi, &gpsi, &Hpsi);
    Eigen::Matrix<double, 6, 6> Hc = Ju.transpose() * c2.asDiagonal() * Ju + Hpsi;
    Eigen::Matrix<double, 6, 1> gc = Ju.transpose() * c1;
    Hc *= mu;
    // z w.r.t. base-local (theta; -r) and foot-local (p).
    Eigen::Matrix<double, 6, 24> Jb = Eigen::Matrix<double, 6, 24>::Zero();
    for (int e = 0; e < 2; ++e)
      for (int d = 0; d < 3; ++d) {
        const double wx = e == 0 ? b.pos.x0 : b.pos.x1, wv = e == 0 ? b.pos.v0 : b.pos.v1;
        Jb(d, 12 * e + base_var::kEuler + d) = wx;
        Jb(d, 12 * e + base_var::kEulerRate + d) = wv;
        Jb(3 + d, 12 * e + base_var::kPos + d) = -wx;
        Jb(3 + d, 12 * e + base_var::kVel + d) = -wv;
      }
    addBase(smp.poly, Jb.transpose() * Hc * Jb);
    const Eigen::Matrix<double, 3, Eigen::Dynamic>& Jp = me.dpos;
    const Eigen::Matrix3d Hdd = Hc.block<3, 3>(3, 3);
    Eigen::Matrix<double, Eigen::Dynamic, 3>& PH = scratch_f3[smp.foot];
    PH.noalias() = Jp.transpose() * Hdd;
    Hff[smp.foot].noalias() += PH * Jp;
    const int o = Ly.baseVar(smp.poly, 0);
    const Eigen::Matrix<double, 3, 24> HJ = Hc.block<3, 6>(3, 0) * Jb;
    Hfb[smp.foot].middleCols<24>(o).noalias() += Jp.transpose() * HJ;
    f.motion.addWeightedHessian(x + f.offset, smp.t, Vec3(mu * gc.tail<3>()), &Hff[smp.foot]);
  }

  // Terrain height of stance footholds and the swing apex: -lambda * Hessian of h.
  for (int i = 0; i < kNumFeet; ++i) {
    const FootLayout& f = Ly.feet[i];
    for (int s = 0; s < 2; ++s) {
      const int l = s == 0 ? foot_var::kStance1Pos : foot_var::kStance2Pos;
      const double lv = lam[row_terrain + 2 * i + s];
      Hff[i].block<2, 2>(l, l) -= lv * Ly.terrain->heightHessian(x[f.offset + l], x[f.offset + l + 1]);
    }
    const int la = foot_var::kApexPos;
    Hff[i].block<2, 2>(la, la) -=
        lam[row_clear + 3 * i] * Ly.terrain->heightHessian(x[f.offset + la], x[f.offset + la + 1]);
    // Mid-swing samples.
    const double* pb = x + f.offset;
    const double Tp = pb[foot_var::kSwingDuration] / 2.0;
    const Eigen::Map<const Vec3> P1(pb + foot_var::kStance1Pos), A(pb + foot_var::kApexPos),
        P2(pb + foot_var::kStance2Pos);
    const Vec3 vA(pb[foot_var::kApexVelXY], pb[foot_var::kApexVelXY + 1], 0.0);
    const Vec3 vT(0.0, 0.0, pb[foot_var::kTouchdownVz]);
    for (int half = 0; half < 2; ++half) {
      const double lv = lam[row_clear + 3 * i + 1 + half];
      const Vec3 mid = half == 0 ? Vec3(0.5 * P1 + 0.5 * A - Tp / 8.0 * vA) : Vec3(0.5 * A + 0.5 * P2 + Tp / 8.0 * (vA - vT));
      const terrain::HeightSample hs = Ly.terrain->sample(mid.x(), mid.y());
      Eigen::Matrix<double, 2, foot_var::kForces> Dxy = Eigen::Matrix<double, 2, foot_var::kForces>::Zero();
      const double sgn = half == 0 ? -1.0 : 1.0;
      Dxy.col(foot_var::kSwingDuration) = sgn * vA.head<2>() / 16.0;
      const int first = half == 0 ? foot_var::kStance1Pos : foot_var::kStance2Pos;
      Dxy(0, first) = Dxy(0, foot_var::kApexPos) = 0.5;
      Dxy(1, first + 1) = Dxy(1, foot_var::kApexPos + 1) = 0.5;
      Dxy(0, foot_var::kApexVelXY) = sgn * Tp / 8.0;
      Dxy(1, foot_var::kApexVelXY + 1) = sgn * Tp / 8.0;
      Hff[i].topLeftCorner<foot_var::kForces, foot_var::kForces>() -= lv * Dxy.transpose() * hs.hessian * Dxy;
      // Bilinear T_swing x velocities: d2 mid / dT dv = sgn/16 (x, y), and -1/16 for vz (second half).
      const double gx = -hs.gradient.x(), gy = -hs.gradient.y();
      const int cT = foot_var::kSwingDuration;
      auto sym = [&](int a, int c, double v) {
        Hff[i](a, c) += v;
        Hff[i](c, a) += v;
      };
      sym(cT, foot_var::kApexVelXY, lv * gx * sgn / 16.0);
      sym(cT, foot_var::kApexVelXY + 1, lv * gy * sgn / 16.0);
      if (half == 1) sym(cT, foot_var::kTouchdownVz, -lv / 16.0);
    }
  }

  swing_path.addHessian(Ly, x, lam + row_swing_path, &Hff);

  // Friction rows: bilinear force x terrain normal (zero on planes).
  {
    int node_row = row_force;
    for (int i = 0; i < kNumFeet; ++i) {
      const FootLayout& f = Ly.feet[i];
      const int nf = f.stance1_force_nodes + f.stance2_force_nodes;
      for (int k = 0; k < nf; ++k, node_row += 5) {
        const int pl = k < f.stance1_force_nodes ? foot_var::kStance1Pos : foot_var::kStance2Pos;
        const int fl = foot_var::kForces + 6 * k;
        const terrain::HeightSample hs = Ly.terrain->sample(x[f.offset + pl], x[f.offset + pl + 1]);
        if (hs.hessian.isZero(0.0)) continue;
        const TerrainFrame tf = terrainFrame(hs);
        for (int e = 0; e < 2; ++e) {
          Vec3 coef = lam[node_row] * tf.dn[e];
          for (int q = 0; q < 4; ++q) {
            const double sgn = (q % 2 == 0) ? 1.0 : -1.0;
            const Vec3& dt = q < 2 ? tf.dt1[e] : tf.dt2[e];
            coef += lam[node_row + 1 + q] * (sgn * dt - mu_pyr * tf.dn[e]);
          }
          for (int d = 0; d < 3; ++d) {
            Hff[i](fl + d, pl + e) += coef[d];
            Hff[i](pl + e, fl + d) += coef[d];
          }
        }
      }
    }
  }
}

}  // namespace stride::planner
