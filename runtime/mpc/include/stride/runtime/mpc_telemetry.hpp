#pragma once
// What the MPC side tells the outside: plan_t and solver_stats_t messages (lcm-spy, logs), and a
// tracking log of planned against executed motion for the run report (the paper's Fig. 9).

#include <stride/mpc/mpc_controller.hpp>
#include <stride_lcm/plan_t.hpp>
#include <stride_lcm/solver_stats_t.hpp>

#include <string>
#include <vector>

namespace stride::runtime {

// The plan sampled every dt over its horizon.
stride_lcm::plan_t toPlanMessage(const mpc::MpcPlan& plan, double dt, int64_t utime, int64_t seq);
stride_lcm::solver_stats_t toSolverStatsMessage(const mpc::CycleReport& report, const std::string& initializer,
                                                int64_t utime, int64_t seq);

// Planned (the WBC's reference) against executed (measured) base and feet, decimated; memory
// reserved up front so recording on the WBC thread does not allocate.
class TrackingLog {
 public:
  struct Row {
    double t;
    float base_ref[6], base_meas[6];  // x y z roll pitch yaw
    float foot_ref[12], foot_meas[12];
    uint8_t contact_ref, plan_in_force;
  };
  TrackingLog(double duration_s, int every_n_ticks = 4);
  void record(double t, const wbc::WbcState& state, const wbc::WbcReference& ref, const std::array<Eigen::Vector3d, 4>& feet_meas,
              bool plan_in_force) noexcept;
  bool writeCsv(const std::string& path) const;
  size_t size() const { return rows_.size(); }
  // The executed footholds: each foot's measured position in the middle of each planned stance
  // (plan in force, at least 5 rows long). Read after recording has stopped.
  std::vector<Eigen::Vector3d> midStanceFeet() const;

 private:
  std::vector<Row> rows_;
  int every_, count_ = 0;
};

}  // namespace stride::runtime
