#pragma once
// Which feet the QP treats as stance, and the swing setpoints of late feet (paper Sec. III-F):
// a foot whose planned touchdown has passed without measured contact keeps moving down, at the
// planned touchdown speed (or a minimum), until contact is detected or a depth limit is reached.

#include <stride/wbc/types.hpp>

namespace stride::wbc {

enum class FootMode : int8_t {
  Stance = 0,  // planned stance and in contact (or was in stance: a flickering sensor keeps it)
  Swing = 1,   // planned swing: track the plan
  Regain = 2,  // planned stance, no contact yet: continue downward until contact
};

class ContactLogic {
 public:
  explicit ContactLogic(const WbcGains& gains) : gains_(gains) { reset(); }
  void reset();

  // Updates the foot modes from the plan and the measured contacts and rewrites `ref` in place
  // for feet in Regain (position, velocity, acceleration of the downward continuation; the
  // planned force zeroed). `time` in seconds on the runtime clock.
  void update(double time, const ContactFlags& measured, const FootArray& measured_foot_pos, WbcReference* ref);

  FootMode mode(int leg) const { return mode_[static_cast<size_t>(leg)]; }
  bool stance(int leg) const { return mode(leg) == FootMode::Stance; }
  int regainEvents() const { return regain_events_; }

 private:
  WbcGains gains_;
  std::array<FootMode, kNumLegs> mode_{};
  std::array<bool, kNumLegs> initialized_{};
  FootArray regain_start_pos_ = zeroFeet();
  std::array<double, kNumLegs> regain_start_time_{};
  std::array<double, kNumLegs> regain_speed_{};
  FootArray last_swing_vel_ = zeroFeet();
  std::array<int, kNumLegs> no_contact_ticks_{};
  int regain_events_ = 0;
};

}  // namespace stride::wbc
