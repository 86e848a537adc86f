#include "stride/runtime/mpc_telemetry.hpp"

#include <stride/planner/euler.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>

namespace stride::runtime {

namespace {
Eigen::Vector3d rpyOf(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), -std::asin(std::clamp(R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0)));
}
}  // namespace

stride_lcm::plan_t toPlanMessage(const mpc::MpcPlan& plan, double dt, int64_t utime, int64_t seq) {
  stride_lcm::plan_t m;
  m.utime = utime;
  m.seq = seq;
  m.mpc_cycle = plan.cycle;
  m.t_start = plan.t0;
  m.dt = dt;
  const int n = static_cast<int>(std::floor(plan.solution.horizon() / dt + 1e-9)) + 1;
  m.n_samples = n;
  auto v3 = [](const Eigen::Vector3d& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  for (int k = 0; k < n; ++k) {
    const planner::PlanSample s = plan.solution.sample(k * dt);
    m.base_pos.push_back(v3(s.base_position));
    m.base_rpy.push_back(v3(s.base_euler));
    m.base_lin_vel.push_back(v3(s.base_linear_velocity));
    m.base_ang_vel.push_back(v3(s.base_angular_velocity));
    std::vector<double> fp, ff;
    std::vector<int8_t> c;
    for (int i = 0; i < 4; ++i) {
      for (int d = 0; d < 3; ++d) {
        fp.push_back(s.foot_position[static_cast<size_t>(i)][d]);
        ff.push_back(s.foot_force[static_cast<size_t>(i)][d]);
      }
      c.push_back(s.contact[static_cast<size_t>(i)] ? 1 : 0);
    }
    m.foot_pos.push_back(fp);
    m.foot_force.push_back(ff);
    m.contact.push_back(c);
  }
  for (int i = 0; i < 4; ++i) {
    const planner::FootSchedule f = plan.solution.schedule(i);
    // Phases from the plan's t0: [fixed swing], stance 1, swing, stance 2.
    std::vector<double> d;
    if (f.starts_in_swing) d.push_back(f.window_start);
    d.push_back(f.lift_off - std::max(0.0, f.window_start));
    d.push_back(f.touchdown - f.lift_off);
    d.push_back(plan.solution.horizon() - f.touchdown);
    m.first_phase_stance[i] = f.starts_in_swing ? 0 : 1;
    for (int j = 0; j < 4; ++j) m.phase_durations[i][j] = j < static_cast<int>(d.size()) ? d[static_cast<size_t>(j)] : 0.0;
  }
  return m;
}

stride_lcm::solver_stats_t toSolverStatsMessage(const mpc::CycleReport& r, const std::string& initializer, int64_t utime,
                                                int64_t seq) {
  stride_lcm::solver_stats_t m;
  m.utime = utime;
  m.seq = seq;
  m.mpc_cycle = r.cycle;
  m.initializer = initializer;
  m.status = r.stats.ipopt_status;
  m.goal_clamped = r.goal_clamped;
  m.reason = r.accepted ? "" : r.reason;
  m.accepted = r.accepted;
  m.fallback = !r.accepted;
  m.n_iter = static_cast<int32_t>(r.stats.per_iteration.size());
  for (const auto& it : r.stats.per_iteration) {
    m.cost.push_back(it.cost);
    m.inf_pr.push_back(it.inf_pr);
  }
  m.init_ms = r.init_ms;
  m.solve_ms = r.stats.solve_ms;
  m.plan_start = r.t_next;
  m.n_variables = r.variables;
  m.n_constraints = r.constraints;
  return m;
}

TrackingLog::TrackingLog(double duration_s, int every_n_ticks) : every_(std::max(1, every_n_ticks)) {
  rows_.reserve(static_cast<size_t>(duration_s * 400.0 / every_) + 64);
}

void TrackingLog::record(double t, const wbc::WbcState& s, const wbc::WbcReference& ref,
                         const std::array<Eigen::Vector3d, 4>& feet, bool plan_in_force) noexcept {
  if (count_++ % every_ != 0 || rows_.size() == rows_.capacity()) return;
  Row r{};
  r.t = t;
  const Eigen::Vector3d a = rpyOf(ref.base_quat), b = rpyOf(s.base_quat);
  for (int d = 0; d < 3; ++d) {
    r.base_ref[d] = static_cast<float>(ref.base_pos[d]);
    r.base_ref[3 + d] = static_cast<float>(a[d]);
    r.base_meas[d] = static_cast<float>(s.base_pos[d]);
    r.base_meas[3 + d] = static_cast<float>(b[d]);
  }
  for (int i = 0; i < 4; ++i)
    for (int d = 0; d < 3; ++d) {
      r.foot_ref[3 * i + d] = static_cast<float>(ref.foot_pos[static_cast<size_t>(i)][d]);
      r.foot_meas[3 * i + d] = static_cast<float>(feet[static_cast<size_t>(i)][d]);
    }
  for (int i = 0; i < 4; ++i) r.contact_ref |= static_cast<uint8_t>(ref.contact[static_cast<size_t>(i)] ? (1 << i) : 0);
  r.plan_in_force = plan_in_force ? 1 : 0;
  rows_.push_back(r);
}

std::vector<Eigen::Vector3d> TrackingLog::midStanceFeet() const {
  std::vector<Eigen::Vector3d> out;
  for (int foot = 0; foot < 4; ++foot) {
    size_t start = 0;
    bool in_stance = false;
    for (size_t k = 0; k <= rows_.size(); ++k) {
      const bool stance = k < rows_.size() && rows_[k].plan_in_force && (rows_[k].contact_ref & (1u << foot));
      if (stance && !in_stance) start = k;
      if (!stance && in_stance && k - start >= 5) {
        const float* m = rows_[(start + k) / 2].foot_meas + 3 * foot;
        out.emplace_back(m[0], m[1], m[2]);
      }
      in_stance = stance;
    }
  }
  return out;
}

bool TrackingLog::writeCsv(const std::string& path) const {
  std::ofstream out(path);
  if (!out) return false;
  out << "t";
  const char* axes[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  for (const char* a : axes) out << ",ref_" << a;
  for (const char* a : axes) out << ",meas_" << a;
  const char* legs[4] = {"LF", "RF", "LH", "RH"};
  for (const char* l : legs)
    for (const char* a : {"x", "y", "z"}) out << ",ref_" << l << "_" << a;
  for (const char* l : legs)
    for (const char* a : {"x", "y", "z"}) out << ",meas_" << l << "_" << a;
  out << ",contact_ref,plan_in_force\n";
  char buf[64];
  for (const Row& r : rows_) {
    std::snprintf(buf, sizeof(buf), "%.4f", r.t);
    out << buf;
    auto put = [&](const float* v, int n) {
      for (int k = 0; k < n; ++k) {
        std::snprintf(buf, sizeof(buf), ",%.5f", static_cast<double>(v[k]));
        out << buf;
      }
    };
    put(r.base_ref, 6);
    put(r.base_meas, 6);
    put(r.foot_ref, 12);
    put(r.foot_meas, 12);
    out << "," << static_cast<int>(r.contact_ref) << "," << static_cast<int>(r.plan_in_force) << "\n";
  }
  return static_cast<bool>(out);
}

}  // namespace stride::runtime
