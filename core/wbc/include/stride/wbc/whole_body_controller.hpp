#pragma once
// The whole-body controller: one weighted QP per tick over x = [qdd (18), F (12)].
//   equalities   floating-base rows of  M qdd + h = S' tau + J' F   (6)
//                stance foot i:  J_i qdd + Jdot_i qd = 0;  non-stance foot i:  F_i = 0   (3 each)
//   inequalities friction pyramid and normal-force range per foot (5 each), |tau| <= limit (12)
//   objectives   base linear / angular acceleration = reference + PD, swing (and regaining)
//                feet = reference + PD, forces near the reference, small regularization
// tau is recovered from the actuated rows. The problem keeps one size (30 x 18 x 32) whatever
// the contacts, so ProxQP is set up once and warm-started every tick (see WbcGains).
// The tick does not allocate.

#include <stride/robot/robot_description.hpp>
#include <stride/wbc/contact_logic.hpp>
#include <stride/wbc/controller_model.hpp>
#include <stride/wbc/task_qp.hpp>
#include <stride/wbc/types.hpp>

#include <memory>

namespace stride::wbc {

inline constexpr int kNumEqualities = 6 + kNumForces;             // 18
inline constexpr int kFrictionRowsPerLeg = 5;  // the friction diamond 4, normal force 1
inline constexpr int kNumInequalities = kFrictionRowsPerLeg * kNumLegs + kNumJoints;  // 32

class WholeBodyController {
 public:
  // dt: control period (s), used for the joint targets sent with the torques.
  WholeBodyController(const robot::RobotDescription& description, std::unique_ptr<ControllerModel> model,
                      const WbcGains& gains, double dt);

  // One tick: buildProblem + solveProblem + extractOutput.
  const WbcOutput& tick(const WbcState& state, const WbcReference& reference);

  // The stages, public so the benchmark can time them separately.
  void buildProblem(const WbcState& state, const WbcReference& reference);
  bool solveProblem();
  const WbcOutput& extractOutput();

  const ControllerModel& model() const { return *model_; }
  // Sets the model to a state (e.g. to read the feet before the first reference). No allocation.
  const ControllerModel& updateModel(const WbcState& state) {
    model_->update(state);
    return *model_;
  }
  const ContactLogic& contacts() const { return contacts_; }
  const WbcReference& effectiveReference() const { return ref_; }  // after contact regain
  const WbcGains& gains() const { return gains_; }
  const TaskQp& qp() const { return qp_; }
  const WbcOutput& output() const { return out_; }
  long failedSolves() const { return failed_solves_; }
  long fallbacks() const { return fallbacks_; }
  long kneeGuardTicks() const { return knee_guard_ticks_; }  // ticks with a knee inside the guard
  long jointTargetClamps() const { return joint_target_clamps_; }  // ticks with a target held in the joint range or speed
  void reset();

 private:
  std::unique_ptr<ControllerModel> model_;
  WbcGains gains_;
  double dt_;
  JointVector torque_limit_;
  JointVector q_lower_, q_upper_, qd_limit_;  // the URDF's joint range, gains' speed bound: targets stay inside
  std::array<double, kNumLegs> knee_side_{};  // sign of each knee's nominal angle
  ContactLogic contacts_;
  TaskQp qp_;
  WbcState state_;
  WbcReference ref_;
  WbcOutput out_;
  JointVector last_good_tau_ = JointVector::Zero();
  bool have_good_tau_ = false;
  ContactFlags last_stance_{};
  bool solved_ = false;
  long failed_solves_ = 0;
  long fallbacks_ = 0;
  long knee_guard_ticks_ = 0;
  long joint_target_clamps_ = 0;
};

}  // namespace stride::wbc
