// stride_robot_mujoco: the generated MJCF against MuJoCo's own URDF import, the stride joint
// order, floating-base sizes, FK against RobotDescription, and a standing contact check.
#include <stride/robot/mujoco_model.hpp>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <string>

using stride::robot::JointVector;
using stride::robot::kNumJoints;
using stride::robot::kNumLegs;
using stride::robot::MujocoBuildOptions;
using stride::robot::MujocoModel;
using stride::robot::RobotDescription;
using stride::robot::Vec3;

namespace {

const RobotDescription& description() {
  static const RobotDescription d = RobotDescription::fromUrdfFile(RobotDescription::defaultUrdfPath());
  return d;
}

Eigen::Matrix3d inertiaWorldAligned(const mjModel* m, int body) {
  Eigen::Quaterniond q(m->body_iquat[4 * body], m->body_iquat[4 * body + 1], m->body_iquat[4 * body + 2],
                       m->body_iquat[4 * body + 3]);
  Eigen::Vector3d diag(m->body_inertia[3 * body], m->body_inertia[3 * body + 1], m->body_inertia[3 * body + 2]);
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  return r * diag.asDiagonal() * r.transpose();
}

}  // namespace

TEST(MujocoModel, MatchesMujocosOwnUrdfImportBodyByBody) {
  char err[1000] = {0};
  mjModel* ref = mj_loadXML(RobotDescription::defaultUrdfPath().c_str(), nullptr, err, sizeof err);
  ASSERT_NE(ref, nullptr) << err;
  MujocoBuildOptions opt;
  opt.floating_base = false;
  opt.actuators = false;
  opt.imu_sensors = false;
  const MujocoModel ours = MujocoModel::build(description(), opt);
  const mjModel* m = ours.model();
  EXPECT_EQ(m->nbody, ref->nbody);
  EXPECT_EQ(m->njnt, ref->njnt);
  EXPECT_EQ(m->ngeom, ref->ngeom);
  for (int b = 1; b < ref->nbody; ++b) {
    const char* name = mj_id2name(ref, mjOBJ_BODY, b);
    const int ob = mj_name2id(m, mjOBJ_BODY, name);
    ASSERT_GE(ob, 0) << name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(m->body_pos[3 * ob + k], ref->body_pos[3 * b + k], 1e-12) << name;
      EXPECT_NEAR(m->body_ipos[3 * ob + k], ref->body_ipos[3 * b + k], 1e-12) << name;
    }
    EXPECT_NEAR(m->body_mass[ob], ref->body_mass[b], 1e-12) << name;
    EXPECT_LT((inertiaWorldAligned(m, ob) - inertiaWorldAligned(ref, b)).norm(), 1e-10) << name;
  }
  for (int j = 0; j < ref->njnt; ++j) {
    const char* name = mj_id2name(ref, mjOBJ_JOINT, j);
    const int oj = mj_name2id(m, mjOBJ_JOINT, name);
    ASSERT_GE(oj, 0) << name;
    EXPECT_EQ(m->jnt_limited[oj], ref->jnt_limited[j]) << name;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(m->jnt_axis[3 * oj + k], ref->jnt_axis[3 * j + k], 1e-12) << name;
    for (int k = 0; k < 2; ++k) EXPECT_NEAR(m->jnt_range[2 * oj + k], ref->jnt_range[2 * j + k], 1e-12) << name;
  }
  // Geoms: same shapes on the same bodies (sizes and poses).
  for (int g = 0; g < ref->ngeom; ++g) {
    const char* body = mj_id2name(ref, mjOBJ_BODY, ref->geom_bodyid[g]);
    bool found = false;
    for (int og = 0; og < m->ngeom && !found; ++og) {
      if (std::string(mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[og])) != body) continue;
      if (m->geom_type[og] != ref->geom_type[g]) continue;
      double d = 0;
      for (int k = 0; k < 3; ++k) d += std::abs(m->geom_size[3 * og + k] - ref->geom_size[3 * g + k]) +
                                       std::abs(m->geom_pos[3 * og + k] - ref->geom_pos[3 * g + k]);
      found = d < 1e-9;
    }
    EXPECT_TRUE(found) << "geom " << g << " on " << body;
  }
  mj_deleteModel(ref);
}

TEST(MujocoModel, FloatingBaseSizesMassAndStrideJointOrder) {
  const MujocoModel mm = MujocoModel::build(description());
  const mjModel* m = mm.model();
  EXPECT_EQ(m->nq, 19);
  EXPECT_EQ(m->nv, 18);
  EXPECT_EQ(m->nu, 12);
  EXPECT_NEAR(mj_getTotalmass(m), 52.135, 1e-3);
  EXPECT_NEAR(mj_getTotalmass(m), description().totalMass(), 1e-9);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.0005);
  const auto& ix = mm.index();
  EXPECT_EQ(ix.base_qpos_adr, 0);
  EXPECT_EQ(ix.base_dof_adr, 0);
  for (int i = 0; i < kNumJoints; ++i) {
    const size_t s = static_cast<size_t>(i);
    EXPECT_EQ(std::string(mj_id2name(m, mjOBJ_JOINT, ix.joint_id[s])), RobotDescription::jointName(i));
    EXPECT_EQ(std::string(mj_id2name(m, mjOBJ_ACTUATOR, ix.actuator_id[s])), RobotDescription::jointName(i));
    EXPECT_EQ(m->actuator_trnid[2 * ix.actuator_id[s]], ix.joint_id[s]);
    EXPECT_DOUBLE_EQ(m->actuator_ctrlrange[2 * ix.actuator_id[s] + 1], description().torqueLimits()[i]);
    EXPECT_EQ(ix.qpos_adr[s], 7 + i);  // generated in stride order
    EXPECT_EQ(ix.dof_adr[s], 6 + i);
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const size_t s = static_cast<size_t>(leg);
    EXPECT_EQ(std::string(mj_id2name(m, mjOBJ_BODY, ix.foot_body[s])), RobotDescription::footName(leg));
    EXPECT_EQ(m->geom_type[ix.foot_geom[s]], mjGEOM_SPHERE);
    EXPECT_NEAR(m->geom_size[3 * ix.foot_geom[s]], description().footRadius(), 1e-12);
    EXPECT_TRUE(ix.isFootGeom(ix.foot_geom[s]));
    EXPECT_TRUE(ix.isRobotGeom(m, ix.foot_geom[s]));
  }
  EXPECT_GE(ix.imu_quat_adr, 0);
  EXPECT_GE(ix.imu_gyro_adr, 0);
  EXPECT_GE(ix.imu_acc_adr, 0);
}

TEST(MujocoModel, FootForwardKinematicsMatchesRobotDescription) {
  const MujocoModel mm = MujocoModel::build(description());
  const mjModel* m = mm.model();
  auto d = mm.makeData();
  std::mt19937_64 rng(3);
  const JointVector lo = description().lowerLimits(), hi = description().upperLimits();
  // A non-trivial base pose: FK must be reported relative to it.
  const Vec3 base_pos(0.3, -0.2, 0.55);
  const Eigen::Quaterniond base_quat = Eigen::AngleAxisd(0.4, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.1, Vec3::UnitY()) *
                                       Eigen::AngleAxisd(0.2, Vec3::UnitX());
  for (int trial = 0; trial < 20; ++trial) {
    JointVector q;
    for (int i = 0; i < kNumJoints; ++i) {
      const double a = std::max(lo[i], -2.5), b = std::min(hi[i], 2.5);
      q[i] = a + (b - a) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
    }
    mm.setBase(d.get(), base_pos, base_quat);
    mm.setJoints(d.get(), q);
    mj_kinematics(m, d.get());
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const int g = mm.index().foot_geom[static_cast<size_t>(leg)];
      const Vec3 world(d->geom_xpos[3 * g], d->geom_xpos[3 * g + 1], d->geom_xpos[3 * g + 2]);
      const Vec3 in_base = base_quat.conjugate() * (world - base_pos);
      const Vec3 expected = description().footPositionBase(leg, q.segment<3>(3 * leg));
      EXPECT_LT((in_base - expected).norm(), 1e-9) << "leg " << leg << " trial " << trial;
    }
  }
}

TEST(MujocoModel, SceneHasGroundBoxesAndNoSelfCollision) {
  MujocoBuildOptions opt;
  opt.ground_plane = true;
  opt.boxes.push_back({Vec3(1.5, 0, 0.1), Vec3(1.0, 4.0, 0.2), 0.0});
  opt.boxes.push_back({Vec3(3.0, 0.5, 0.05), Vec3(0.5, 0.5, 0.1), 0.3});
  const MujocoModel mm = MujocoModel::build(description(), opt);
  const mjModel* m = mm.model();
  const auto& ix = mm.index();
  ASSERT_GE(ix.ground_geom, 0);
  ASSERT_EQ(ix.terrain_geoms.size(), 2u);
  EXPECT_FALSE(ix.isRobotGeom(m, ix.ground_geom));
  EXPECT_NEAR(m->geom_size[3 * ix.terrain_geoms[1] + 2], 0.05, 1e-12);
  EXPECT_NEAR(m->geom_quat[4 * ix.terrain_geoms[1] + 3], std::sin(0.15), 1e-12);
  EXPECT_EQ(m->vis.global.offwidth, 1280);
  // Groups: a ray that skips group 1 passes through the robot and hits the terrain.
  for (int g = 0; g < m->ngeom; ++g)
    EXPECT_EQ(m->geom_group[g], ix.isRobotGeom(m, g) ? stride::robot::kRobotGeomGroup
                                                     : stride::robot::kTerrainGeomGroup);
  // Folded legs overlapping the base: no contacts unless something touches the terrain.
  auto d = mm.makeData();
  JointVector q = description().nominalJoints();
  mm.setBase(d.get(), Vec3(-2, 0, 2.0), Eigen::Quaterniond::Identity());
  for (int leg = 0; leg < kNumLegs; ++leg) q[3 * leg + 2] *= 3.0;
  mm.setJoints(d.get(), q);
  mj_forward(m, d.get());
  EXPECT_EQ(d->ncon, 0);
  const mjtNum from[3] = {-2, 0, 3}, down[3] = {0, 0, -1};
  int hit = -1;
  EXPECT_LT(mj_ray(m, d.get(), from, down, nullptr, 1, -1, &hit), 1.2);
  EXPECT_TRUE(ix.isRobotGeom(m, hit));
  const mjtByte terrain_only[6] = {1, 0, 0, 0, 0, 0};
  EXPECT_NEAR(mj_ray(m, d.get(), from, down, terrain_only, 1, -1, &hit), 3.0, 1e-9);
  EXPECT_EQ(hit, ix.ground_geom);
}

TEST(MujocoModel, StandsOnItsFeetWithSmallPenetration) {
  MujocoBuildOptions opt;
  opt.ground_plane = true;
  const MujocoModel mm = MujocoModel::build(description(), opt);
  const mjModel* m = mm.model();
  auto d = mm.makeData();
  const JointVector q0 = description().nominalJoints();
  const double h0 = description().srbd().nominal_base_height;
  mm.setBase(d.get(), Vec3(0, 0, h0 + 0.005), Eigen::Quaterniond::Identity());
  mm.setJoints(d.get(), q0);
  const auto& ix = mm.index();
  for (int step = 0; step < 4000; ++step) {  // 2 s, PD on the nominal stance through the motors
    const JointVector q = mm.jointPositions(d.get()), qd = mm.jointVelocities(d.get());
    for (int i = 0; i < kNumJoints; ++i) d->ctrl[ix.actuator_id[static_cast<size_t>(i)]] = 300 * (q0[i] - q[i]) - 8 * qd[i];
    mj_step(m, d.get());
  }
  // Only the feet touch the ground; each carries some load; the sphere sinks about a millimetre.
  double total_normal = 0;
  for (int c = 0; c < d->ncon; ++c) {
    const auto& con = d->contact[c];
    const int robot_geom = ix.isRobotGeom(m, con.geom1) ? con.geom1 : con.geom2;
    EXPECT_TRUE(ix.isFootGeom(robot_geom));
    EXPECT_LT(-con.dist, 0.002);  // measured 0.85 mm
    double f[6];
    mj_contactForce(m, d.get(), c, f);
    total_normal += f[0];
  }
  EXPECT_NEAR(total_normal, 52.135 * 9.81, 15.0);
  EXPECT_NEAR(mm.basePosition(d.get()).z(), h0, 0.03);
}

TEST(MujocoModel, BadBoxIsAnError) {
  MujocoBuildOptions opt;
  opt.boxes.push_back({Vec3(0, 0, 0), Vec3(1.0, -1.0, 0.2), 0.0});
  EXPECT_THROW(MujocoModel::build(description(), opt), stride::robot::MujocoModelError);
}

TEST(MujocoModel, MeshGeometryIsAnErrorNamingTheLink) {
  std::string xml = description().urdfXml();
  const std::string anchor = "<link name=\"LF_THIGH\">";
  const size_t at = xml.find(anchor);
  ASSERT_NE(at, std::string::npos);
  xml.insert(at + anchor.size(), "<collision><geometry><mesh filename=\"thigh.stl\"/></geometry></collision>");
  const RobotDescription with_mesh = RobotDescription::fromUrdfString(xml);
  try {
    MujocoModel::build(with_mesh);
    FAIL() << "no exception";
  } catch (const stride::robot::MujocoModelError& e) {
    EXPECT_NE(std::string(e.what()).find("LF_THIGH"), std::string::npos) << e.what();
  }
}
