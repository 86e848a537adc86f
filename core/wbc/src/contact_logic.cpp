#include "stride/wbc/contact_logic.hpp"

#include <algorithm>
#include <cmath>

namespace stride::wbc {

void ContactLogic::reset() {
  mode_.fill(FootMode::Stance);
  initialized_.fill(false);
  regain_events_ = 0;
  for (auto& v : last_swing_vel_) v.setZero();
  no_contact_ticks_.fill(0);
}

void ContactLogic::update(double time, const ContactFlags& measured, const FootArray& foot_pos, WbcReference* ref) {
  for (size_t l = 0; l < static_cast<size_t>(kNumLegs); ++l) {
    const bool planned_stance = ref->contact[l];
    FootMode next = mode_[l];
    if (!initialized_[l]) {
      // First tick: trust the plan for stance feet that touch, the plan's swing otherwise.
      next = planned_stance ? (measured[l] ? FootMode::Stance : FootMode::Regain) : FootMode::Swing;
      initialized_[l] = true;
      if (next == FootMode::Regain) {
        regain_start_pos_[l] = foot_pos[l];
        regain_start_time_[l] = time;
        regain_speed_[l] = gains_.regain_min_speed;
      }
    } else if (!planned_stance) {
      next = FootMode::Swing;
    } else if (measured[l]) {
      next = FootMode::Stance;
      no_contact_ticks_[l] = 0;
    } else if (mode_[l] == FootMode::Stance && ++no_contact_ticks_[l] > gains_.stance_loss_ticks) {
      // A stance foot that has lost contact for longer than a sensor flicker: the no-slip
      // constraint on a foot in the air asks forces the ground cannot give (the QP then fails);
      // bring it back down as a late foot instead.
      next = FootMode::Regain;
      ++regain_events_;
      regain_start_pos_[l] = foot_pos[l];
      regain_start_time_[l] = time;
      regain_speed_[l] = gains_.regain_min_speed;
    } else if (mode_[l] == FootMode::Swing) {
      // Planned touchdown passed without contact: start the downward continuation from where
      // the foot is, at the plan's touchdown speed.
      next = FootMode::Regain;
      ++regain_events_;
      // Continue from the planned touchdown point so the setpoint stays continuous.
      regain_start_pos_[l] = ref->foot_pos[l];
      regain_start_time_[l] = time;
      const double planned = std::max(ref->touchdown_speed[l], -last_swing_vel_[l].z());
      regain_speed_[l] = std::max(planned, gains_.regain_min_speed);
    }
    // A stance foot whose sensor drops for a tick stays in stance: the no-slip constraint is
    // the safer assumption than an unplanned swing.
    mode_[l] = next;

    if (next == FootMode::Swing) {
      last_swing_vel_[l] = ref->foot_vel[l];
    } else if (next == FootMode::Regain) {
      const double depth = std::min(regain_speed_[l] * (time - regain_start_time_[l]), gains_.regain_max_depth);
      const bool moving = depth < gains_.regain_max_depth;
      ref->foot_pos[l] = regain_start_pos_[l] - Vec3(0.0, 0.0, depth);
      ref->foot_vel[l] = Vec3(0.0, 0.0, moving ? -regain_speed_[l] : 0.0);
      ref->foot_acc[l].setZero();
      ref->foot_force[l].setZero();
    }
  }
}

}  // namespace stride::wbc
