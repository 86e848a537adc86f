// Contact regain (paper Sec. III-F): a late foot keeps going down until it touches.
#include <stride/wbc/contact_logic.hpp>

#include <gtest/gtest.h>

using namespace stride::wbc;

namespace {
WbcReference swingRef(double z, double vz) {
  WbcReference r;
  for (int l = 0; l < kNumLegs; ++l) {
    r.contact[l] = true;
    r.foot_pos[l] = Vec3(0.3, 0.2, 0.03);
  }
  r.contact[0] = false;
  r.foot_pos[0] = Vec3(0.35, 0.2, z);
  r.foot_vel[0] = Vec3(0.0, 0.0, vz);
  return r;
}
}  // namespace

TEST(ContactLogic, LateFootContinuesDownUntilContact) {
  WbcGains g;
  ContactLogic cl(g);
  ContactFlags measured{false, true, true, true};
  FootArray feet = zeroFeet();
  // Swing, descending at 0.3 m/s.
  WbcReference r = swingRef(0.05, -0.3);
  cl.update(0.0, measured, feet, &r);
  EXPECT_EQ(cl.mode(0), FootMode::Swing);
  EXPECT_TRUE(cl.stance(1));
  // Planned touchdown at z = 0.03 passes, the terrain is lower: no contact.
  WbcReference td = swingRef(0.03, -0.3);
  td.contact[0] = true;
  td.foot_force[0] = Vec3(0, 0, 100);
  cl.update(0.01, measured, feet, &td);
  EXPECT_EQ(cl.mode(0), FootMode::Regain);
  EXPECT_FALSE(cl.stance(0));
  EXPECT_EQ(cl.regainEvents(), 1);
  EXPECT_NEAR(td.foot_vel[0].z(), -0.3, 1e-12);  // the plan's touchdown speed
  EXPECT_DOUBLE_EQ(td.foot_force[0].norm(), 0.0);
  // 0.1 s later the setpoint is 3 cm lower, same xy.
  WbcReference later = swingRef(0.03, 0.0);
  later.contact[0] = true;
  cl.update(0.11, measured, feet, &later);
  EXPECT_EQ(cl.mode(0), FootMode::Regain);
  EXPECT_NEAR(later.foot_pos[0].z(), 0.0, 1e-9);
  EXPECT_NEAR(later.foot_pos[0].x(), 0.35, 1e-12);
  // Far below: it stops at the depth limit.
  WbcReference deep = swingRef(0.03, 0.0);
  deep.contact[0] = true;
  cl.update(10.0, measured, feet, &deep);
  EXPECT_NEAR(deep.foot_pos[0].z(), 0.03 - g.regain_max_depth, 1e-9);
  EXPECT_DOUBLE_EQ(deep.foot_vel[0].z(), 0.0);
  // Contact: stance, reference untouched.
  measured[0] = true;
  WbcReference touch = swingRef(0.03, 0.0);
  touch.contact[0] = true;
  cl.update(10.01, measured, feet, &touch);
  EXPECT_EQ(cl.mode(0), FootMode::Stance);
  EXPECT_NEAR(touch.foot_pos[0].z(), 0.03, 1e-12);
}

TEST(ContactLogic, SlowTouchdownUsesTheMinimumSpeed) {
  WbcGains g;
  ContactLogic cl(g);
  ContactFlags measured{false, true, true, true};
  FootArray feet = zeroFeet();
  WbcReference r = swingRef(0.04, 0.0);
  cl.update(0.0, measured, feet, &r);
  WbcReference td = swingRef(0.03, 0.0);
  td.contact[0] = true;
  cl.update(0.0025, measured, feet, &td);
  EXPECT_NEAR(td.foot_vel[0].z(), -g.regain_min_speed, 1e-12);
}

TEST(ContactLogic, StanceFootKeepsStanceWhenItsSensorFlickers) {
  WbcGains g;
  ContactLogic cl(g);
  ContactFlags all{true, true, true, true};
  FootArray feet = zeroFeet();
  WbcReference r = swingRef(0.03, 0.0);
  r.contact[0] = true;
  cl.update(0.0, all, feet, &r);
  ContactFlags flicker{true, false, true, true};
  WbcReference r2 = r;
  cl.update(0.0025, flicker, feet, &r2);
  EXPECT_TRUE(cl.stance(1));
}
