#include <stride/lmtr/segment.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stride::lmtr {

using planner::base_var::kStride;
namespace fv = planner::foot_var;
namespace bv = planner::base_var;
using Vec3 = Eigen::Vector3d;

namespace {

const char* const kFeet[] = {"LF", "RF", "LH", "RH"};

// Free force node of a foot for each of the 6 slots (-1: a slot this foot does not have).
std::array<int, kForceSlots> forceSlotNodes(const planner::FootLayout& f) {
  std::array<int, kForceSlots> nodes{};
  for (int s = 0; s < 3; ++s) nodes[static_cast<std::size_t>(s)] = s < f.stance1_force_nodes ? s : -1;
  for (int s = 0; s < 3; ++s) nodes[static_cast<std::size_t>(3 + s)] = f.stance1_force_nodes + s;
  return nodes;
}

int tauBase(int node, int comp) { return node * kStride + comp; }
int tauFoot(int foot, int local) { return kStride * kSegmentBaseNodes + foot * kFootTauDim + local; }

}  // namespace

const char* taskKindName(TaskKind kind) { return kind == TaskKind::kFlat ? "flat" : "terrain"; }

TaskKind parseTaskKind(const std::string& name) {
  if (name == "flat") return TaskKind::kFlat;
  if (name == "terrain") return TaskKind::kTerrain;
  throw std::invalid_argument("LMTR task kind must be 'flat' or 'terrain', got '" + name + "'");
}

int xDim(TaskKind kind) { return kChiDim + kGammaDim + (kind == TaskKind::kTerrain ? kNumFeatures * kFeatureDim : 0); }

std::vector<std::string> xFieldNames(TaskKind kind) {
  std::vector<std::string> n{"roll", "pitch", "vx", "vy", "vz", "wx", "wy", "wz"};
  for (const char* f : kFeet)
    for (const char* c : {"_px", "_py", "_pz", "_clock"}) n.push_back(std::string(f) + c);
  for (const char* c : {"goal_dx", "goal_dy", "goal_dyaw"}) n.push_back(c);
  if (kind == TaskKind::kTerrain)
    for (int k = 0; k < kNumFeatures; ++k)
      for (const char* c : {"_dx", "_dy", "_dh", "_dyaw"}) n.push_back("edge" + std::to_string(k) + c);
  return n;
}

std::vector<std::string> tauFieldNames() {
  std::vector<std::string> n;
  const char* base[] = {"x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "droll", "dpitch", "dyaw"};
  for (int k = 0; k < kSegmentBaseNodes; ++k)
    for (const char* c : base) n.push_back("base" + std::to_string(k) + "_" + c);
  const char* foot[] = {"T_stance1", "T_swing", "P1x", "P1y", "P1z", "apex_x", "apex_y", "apex_z",
                        "apex_vx", "apex_vy", "touchdown_vz", "P2x", "P2y", "P2z"};
  for (const char* f : kFeet) {
    for (const char* c : foot) n.push_back(std::string(f) + "_" + c);
    for (int s = 0; s < kForceSlots; ++s)
      for (const char* c : {"fx", "fy", "fz", "dfx", "dfy", "dfz"})
        n.push_back(std::string(f) + "_force" + std::to_string(s) + "_" + c);
  }
  return n;
}

double wrapAngle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

RelativeFrame RelativeFrame::ofTask(const planner::Task& task) {
  if (!task.terrain) throw std::invalid_argument("LMTR: task without terrain");
  RelativeFrame f;
  const Vec3& r = task.start.position;
  f.origin = Vec3(r.x(), r.y(), task.terrain->height(r.x(), r.y()));
  f.yaw = task.start.euler[2];
  return f;
}

Vec3 RelativeFrame::vectorToLocal(const Vec3& v) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec3(c * v.x() + s * v.y(), -s * v.x() + c * v.y(), v.z());
}
Vec3 RelativeFrame::vectorToWorld(const Vec3& v) const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec3(c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z());
}
Vec3 RelativeFrame::pointToLocal(const Vec3& p) const { return vectorToLocal(p - origin); }
Vec3 RelativeFrame::pointToWorld(const Vec3& p) const { return vectorToWorld(p) + origin; }

void encodeTask(const planner::Task& task, const Pose2& gamma, const std::vector<TerrainFeature>& features,
                TaskKind kind, Eigen::Ref<Eigen::VectorXd> x) {
  if (x.size() != xDim(kind))
    throw std::invalid_argument("encodeTask: x has " + std::to_string(x.size()) + " entries, " + taskKindName(kind) +
                                " needs " + std::to_string(xDim(kind)));
  const RelativeFrame fr = RelativeFrame::ofTask(task);
  const planner::BaseState& b = task.start;
  x[0] = b.euler[0];
  x[1] = b.euler[1];
  x.segment<3>(2) = fr.vectorToLocal(b.linear_velocity);
  x.segment<3>(5) = fr.vectorToLocal(b.angular_velocity);
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootState& f = task.feet[static_cast<std::size_t>(i)];
    x.segment<3>(8 + 4 * i) = fr.vectorToLocal(f.position - b.position);
    x[8 + 4 * i + 3] = f.phase == planner::FootPhase::kStance ? f.time_in_phase : -(f.swing_duration - f.time_in_phase);
  }
  const Vec3 g = fr.vectorToLocal(Vec3(gamma.x - b.position.x(), gamma.y - b.position.y(), 0.0));
  x[kChiDim] = g.x();
  x[kChiDim + 1] = g.y();
  x[kChiDim + 2] = wrapAngle(gamma.yaw - fr.yaw);
  if (kind == TaskKind::kTerrain) {
    for (int k = 0; k < kNumFeatures; ++k) {
      const int o = kChiDim + kGammaDim + kFeatureDim * k;
      if (k < static_cast<int>(features.size())) {
        const TerrainFeature& e = features[static_cast<std::size_t>(k)];
        const Vec3 p = fr.vectorToLocal(Vec3(e.x - b.position.x(), e.y - b.position.y(), 0.0));
        x[o] = p.x();
        x[o + 1] = p.y();
        x[o + 2] = e.height_change;
        x[o + 3] = wrapAngle(e.yaw - fr.yaw);
      } else {
        x[o] = kNoFeatureDistance;
        x[o + 1] = x[o + 2] = x[o + 3] = 0.0;
      }
    }
  }
  if (!x.allFinite()) throw std::invalid_argument("encodeTask: the task or goal has a non-finite value");
}

void requireSegmentLayout(const planner::ProblemLayout& layout) {
  if (layout.num_base_nodes != kSegmentBaseNodes || std::abs(layout.horizon - kSegmentHorizon) > 1e-9)
    throw std::invalid_argument("LMTR segments are 1.2 s with 13 base nodes; this problem has " +
                                std::to_string(layout.num_base_nodes) + " nodes over " +
                                std::to_string(layout.horizon) + " s");
  if (layout.params.force_polys_per_stance != 3)
    throw std::invalid_argument("LMTR segments have 3 force polynomials per stance; this problem has " +
                                std::to_string(layout.params.force_polys_per_stance));
}

void encodeSegment(const planner::Solution& solution, const RelativeFrame& fr, Eigen::Ref<Eigen::VectorXd> tau) {
  const planner::ProblemLayout& L = solution.layout();
  requireSegmentLayout(L);
  if (tau.size() != kTauDim) throw std::invalid_argument("encodeSegment: tau must have " + std::to_string(kTauDim) + " entries");
  const std::vector<double>& v = solution.variables();
  const auto v3 = [&](int i) { return Vec3(v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(i) + 1], v[static_cast<std::size_t>(i) + 2]); };
  for (int k = 0; k < kSegmentBaseNodes; ++k) {
    tau.segment<3>(tauBase(k, bv::kPos)) = fr.pointToLocal(v3(L.baseVar(k, bv::kPos)));
    tau.segment<3>(tauBase(k, bv::kVel)) = fr.vectorToLocal(v3(L.baseVar(k, bv::kVel)));
    const Vec3 e = v3(L.baseVar(k, bv::kEuler));
    tau.segment<3>(tauBase(k, bv::kEuler)) = Vec3(e[0], e[1], e[2] - fr.yaw);
    tau.segment<3>(tauBase(k, bv::kEulerRate)) = v3(L.baseVar(k, bv::kEulerRate));
  }
  tau.tail(planner::kNumFeet * kFootTauDim).setZero();
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootLayout& f = L.feet[static_cast<std::size_t>(i)];
    tau[tauFoot(i, fv::kStance1Duration)] = v[static_cast<std::size_t>(L.footVar(i, fv::kStance1Duration))];
    tau[tauFoot(i, fv::kSwingDuration)] = v[static_cast<std::size_t>(L.footVar(i, fv::kSwingDuration))];
    for (int local : {fv::kStance1Pos, fv::kApexPos, fv::kStance2Pos})
      tau.segment<3>(tauFoot(i, local)) = fr.pointToLocal(v3(L.footVar(i, local)));
    const Vec3 va = fr.vectorToLocal(Vec3(v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY))],
                                          v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY + 1))], 0.0));
    tau[tauFoot(i, fv::kApexVelXY)] = va.x();
    tau[tauFoot(i, fv::kApexVelXY + 1)] = va.y();
    tau[tauFoot(i, fv::kTouchdownVz)] = v[static_cast<std::size_t>(L.footVar(i, fv::kTouchdownVz))];
    const auto nodes = forceSlotNodes(f);
    for (int s = 0; s < kForceSlots; ++s) {
      const int n = nodes[static_cast<std::size_t>(s)];
      if (n < 0) continue;
      const int src = L.footVar(i, fv::kForces + 6 * n);
      tau.segment<3>(tauFoot(i, fv::kForces + 6 * s)) = fr.vectorToLocal(v3(src));
      tau.segment<3>(tauFoot(i, fv::kForces + 6 * s + 3)) = fr.vectorToLocal(v3(src + 3));
    }
  }
}

std::vector<double> decodeSegment(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& fr,
                                  const planner::ProblemLayout& L) {
  requireSegmentLayout(L);
  if (tau.size() != kTauDim) throw std::invalid_argument("decodeSegment: tau must have " + std::to_string(kTauDim) + " entries");
  if (!tau.allFinite()) throw std::invalid_argument("decodeSegment: tau has a non-finite value");
  std::vector<double> v(static_cast<std::size_t>(L.num_variables), 0.0);
  const auto put3 = [&](int i, const Vec3& p) {
    for (int d = 0; d < 3; ++d) v[static_cast<std::size_t>(i + d)] = p[d];
  };
  const auto t3 = [&](int i) { return Vec3(tau[i], tau[i + 1], tau[i + 2]); };
  for (int k = 0; k < kSegmentBaseNodes; ++k) {
    put3(L.baseVar(k, bv::kPos), fr.pointToWorld(t3(tauBase(k, bv::kPos))));
    put3(L.baseVar(k, bv::kVel), fr.vectorToWorld(t3(tauBase(k, bv::kVel))));
    const Vec3 e = t3(tauBase(k, bv::kEuler));
    put3(L.baseVar(k, bv::kEuler), Vec3(e[0], e[1], e[2] + fr.yaw));
    put3(L.baseVar(k, bv::kEulerRate), t3(tauBase(k, bv::kEulerRate)));
  }
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootLayout& f = L.feet[static_cast<std::size_t>(i)];
    v[static_cast<std::size_t>(L.footVar(i, fv::kStance1Duration))] = tau[tauFoot(i, fv::kStance1Duration)];
    v[static_cast<std::size_t>(L.footVar(i, fv::kSwingDuration))] = tau[tauFoot(i, fv::kSwingDuration)];
    for (int local : {fv::kStance1Pos, fv::kApexPos, fv::kStance2Pos})
      put3(L.footVar(i, local), fr.pointToWorld(t3(tauFoot(i, local))));
    const Vec3 va = fr.vectorToWorld(Vec3(tau[tauFoot(i, fv::kApexVelXY)], tau[tauFoot(i, fv::kApexVelXY + 1)], 0.0));
    v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY))] = va.x();
    v[static_cast<std::size_t>(L.footVar(i, fv::kApexVelXY + 1))] = va.y();
    v[static_cast<std::size_t>(L.footVar(i, fv::kTouchdownVz))] = tau[tauFoot(i, fv::kTouchdownVz)];
    const auto nodes = forceSlotNodes(f);
    for (int s = 0; s < kForceSlots; ++s) {
      const int n = nodes[static_cast<std::size_t>(s)];
      if (n < 0) continue;
      const int dst = L.footVar(i, fv::kForces + 6 * n);
      put3(dst, fr.vectorToWorld(t3(tauFoot(i, fv::kForces + 6 * s))));
      put3(dst + 3, fr.vectorToWorld(t3(tauFoot(i, fv::kForces + 6 * s + 3))));
    }
  }
  return v;
}

planner::Goal segmentGoal(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& fr) {
  const int last = kSegmentBaseNodes - 1;
  const Vec3 p = fr.pointToWorld(Vec3(tau[tauBase(last, 0)], tau[tauBase(last, 1)], tau[tauBase(last, 2)]));
  planner::Goal g;
  g.x = p.x();
  g.y = p.y();
  g.yaw = wrapAngle(tau[tauBase(last, bv::kEuler + 2)] + fr.yaw);
  g.stop = false;
  return g;
}

planner::Goal segmentFinalState(const Eigen::Ref<const Eigen::VectorXd>& tau, const RelativeFrame& fr) {
  if (tau.size() != kTauDim) throw std::invalid_argument("segmentFinalState: tau must have " + std::to_string(kTauDim) + " entries");
  const int last = kSegmentBaseNodes - 1;
  const auto t3 = [&](int i) { return Vec3(tau[i], tau[i + 1], tau[i + 2]); };
  planner::Goal g = segmentGoal(tau, fr);
  g.pin_final_state = true;
  g.z = fr.pointToWorld(t3(tauBase(last, bv::kPos))).z();
  g.roll = tau[tauBase(last, bv::kEuler)];
  g.pitch = tau[tauBase(last, bv::kEuler + 1)];
  g.linear_velocity = fr.vectorToWorld(t3(tauBase(last, bv::kVel)));
  // A constant yaw offset of the frame leaves the Euler rates as they are (decodeSegment too).
  g.euler_rate = t3(tauBase(last, bv::kEulerRate));
  return g;
}

planner::GaitTiming segmentGait(const Eigen::Ref<const Eigen::VectorXd>& tau, const planner::Task& task,
                                const planner::GaitTiming& base) {
  planner::GaitTiming g = base;
  double swing_sum = 0.0;
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const planner::FootState& f = task.feet[static_cast<std::size_t>(i)];
    const double t_start = f.phase == planner::FootPhase::kSwing ? f.swing_duration - f.time_in_phase : -f.time_in_phase;
    const double lift = t_start + tau[tauFoot(i, fv::kStance1Duration)];
    g.offsets[static_cast<std::size_t>(i)] = std::clamp(lift / task.horizon, 0.0, 0.99);
    swing_sum += tau[tauFoot(i, fv::kSwingDuration)];
  }
  const double cycle = (1.0 - g.cycle_factor) * task.horizon;
  g.duty_factor = std::clamp(1.0 - swing_sum / planner::kNumFeet / cycle, 0.05, 0.95);
  return g;
}

int repairGaitOverlaps(planner::Task* task, double double_support) {
  const double H = task->horizon;
  const planner::GaitTiming& g = task->gait;
  const double swing = (1.0 - g.duty_factor) * (1.0 - g.cycle_factor) * H;
  std::array<double, planner::kNumFeet> fixed_end{}, lift{};
  std::array<int, planner::kNumFeet> order{};
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const planner::FootState& f = task->feet[ui];
    fixed_end[ui] = f.phase == planner::FootPhase::kSwing ? std::max(0.0, f.swing_duration - f.time_in_phase) : 0.0;
    lift[ui] = g.offsets[ui] * H;
    order[ui] = i;
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return lift[static_cast<std::size_t>(a)] < lift[static_cast<std::size_t>(b)]; });
  // Air intervals of each foot within the horizon: the swing in flight at t = 0, the first swing.
  const auto overlaps = [](double a0, double a1, double b0, double b1) { return a0 < b1 && b0 < a1; };
  int moved = 0;
  std::array<bool, planner::kNumFeet> placed{};
  for (int i : order) {
    const auto ui = static_cast<std::size_t>(i);
    bool was_moved = false;
    for (int pass = 0; pass < 2 * planner::kNumFeet; ++pass) {
      const double l0 = lift[ui], l1 = l0 + swing;
      int on_ground = 0;
      double next = 0.99 * H;  // the earliest landing (plus double support) that may free the swing
      for (int j = 0; j < planner::kNumFeet; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        if (j == i) continue;
        bool air = overlaps(l0, l1, 0.0, fixed_end[uj]);
        double end = fixed_end[uj];
        if (placed[uj] && overlaps(l0, l1, lift[uj], lift[uj] + swing)) {
          air = true;
          end = std::max(end, lift[uj] + swing);
        }
        if (air) next = std::min(next, end + double_support);
        else ++on_ground;
      }
      if (on_ground >= 2 || next <= l0) break;
      lift[ui] = next;
      was_moved = true;
    }
    moved += was_moved ? 1 : 0;
    placed[ui] = true;
    task->gait.offsets[ui] = lift[ui] / H;
  }
  return moved;
}

planner::Task shiftedTask(const planner::Solution& solution, double t, const planner::Task& previous) {
  if (!(t >= 0.0 && t <= solution.horizon())) throw std::invalid_argument("shiftedTask: t outside the solution's horizon");
  const planner::PlanSample s = solution.sample(t);
  planner::Task next = previous;
  next.start.position = s.base_position;
  next.start.euler = s.base_euler;
  next.start.linear_velocity = s.base_linear_velocity;
  next.start.angular_velocity = s.base_angular_velocity;
  for (int i = 0; i < planner::kNumFeet; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const planner::FootSchedule sc = solution.schedule(i);
    const planner::FootState& before = previous.feet[ui];
    planner::FootState& f = next.feet[ui];
    f = planner::FootState{};
    if (sc.starts_in_swing && t < sc.window_start) {  // still in the swing that was fixed
      f.phase = planner::FootPhase::kSwing;
      f.time_in_phase = before.time_in_phase + t;
      f.swing_duration = before.swing_duration;
      f.touchdown_xy = before.touchdown_xy;
      f.position = s.foot_position[ui];
      f.velocity = s.foot_velocity[ui];
    } else if (t < sc.lift_off) {
      f.phase = planner::FootPhase::kStance;
      f.time_in_phase = t - sc.window_start;
      f.position = sc.stance1;
    } else if (t < sc.touchdown) {
      f.phase = planner::FootPhase::kSwing;
      f.time_in_phase = t - sc.lift_off;
      f.swing_duration = sc.touchdown - sc.lift_off;
      f.touchdown_xy = sc.stance2.head<2>();
      f.position = s.foot_position[ui];
      f.velocity = s.foot_velocity[ui];
    } else {
      f.phase = planner::FootPhase::kStance;
      f.time_in_phase = t - sc.touchdown;
      f.position = sc.stance2;
    }
  }
  return next;
}

}  // namespace stride::lmtr
