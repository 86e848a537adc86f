// The robot description against MuJoCo's own kinematics of the same URDF, and its error paths.
#include <stride/robot/robot_description.hpp>

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <urdf_parser/urdf_parser.h>

#include <fstream>
#include <memory>
#include <random>
#include <sstream>

using namespace stride::robot;

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct MjDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
  void operator()(mjData* d) const { mj_deleteData(d); }
};

class RobotVsMujoco : public ::testing::Test {
 protected:
  void SetUp() override {
    robot_ = std::make_unique<RobotDescription>(RobotDescription::fromUrdfFile(RobotDescription::defaultUrdfPath()));
    char err[1000] = "";
    model_.reset(mj_loadXML(RobotDescription::defaultUrdfPath().c_str(), nullptr, err, sizeof(err)));
    ASSERT_TRUE(model_) << "MuJoCo could not load the URDF: " << err;
    data_.reset(mj_makeData(model_.get()));
    for (int i = 0; i < kNumJoints; ++i) {
      const int jid = mj_name2id(model_.get(), mjOBJ_JOINT, RobotDescription::jointName(i).c_str());
      ASSERT_GE(jid, 0) << RobotDescription::jointName(i);
      qadr_[static_cast<size_t>(i)] = model_->jnt_qposadr[jid];
      dadr_[static_cast<size_t>(i)] = model_->jnt_dofadr[jid];
    }
    for (int leg = 0; leg < kNumLegs; ++leg) {
      foot_body_[static_cast<size_t>(leg)] = mj_name2id(model_.get(), mjOBJ_BODY, RobotDescription::footName(leg).c_str());
      ASSERT_GE(foot_body_[static_cast<size_t>(leg)], 0);
    }
  }
  void setJoints(const JointVector& q) {
    for (int i = 0; i < kNumJoints; ++i) data_->qpos[qadr_[static_cast<size_t>(i)]] = q[i];
    mj_kinematics(model_.get(), data_.get());
    mj_comPos(model_.get(), data_.get());
  }
  JointVector randomJoints(std::mt19937_64& rng) {
    JointVector q;
    const JointVector lo = robot_->lowerLimits(), hi = robot_->upperLimits();
    for (int i = 0; i < kNumJoints; ++i) {
      const double l = std::max(lo[i], -3.0), h = std::min(hi[i], 3.0);
      q[i] = std::uniform_real_distribution<double>(l, h)(rng);
    }
    return q;
  }
  std::unique_ptr<RobotDescription> robot_;
  std::unique_ptr<mjModel, MjDeleter> model_;
  std::unique_ptr<mjData, MjDeleter> data_;
  std::array<int, kNumJoints> qadr_{}, dadr_{};
  std::array<int, kNumLegs> foot_body_{};
};

}  // namespace

TEST_F(RobotVsMujoco, MassMatchesUrdfSumAndMujoco) {
  urdf::ModelInterfaceSharedPtr m = urdf::parseURDF(readFile(RobotDescription::defaultUrdfPath()));
  ASSERT_TRUE(m);
  double sum = 0.0;
  for (const auto& [name, link] : m->links_)
    if (link->inertial) sum += link->inertial->mass;
  EXPECT_NEAR(robot_->srbd().mass, sum, 1e-12);
  EXPECT_NEAR(robot_->srbd().mass, mj_getTotalmass(model_.get()), 1e-9);
  EXPECT_NEAR(robot_->srbd().mass, 52.135, 0.01);  // the reference URDF's figure
  EXPECT_EQ(model_->njnt, kNumJoints);
}

TEST_F(RobotVsMujoco, FootPositionsAndJacobiansAgreeOverRandomConfigurations) {
  std::mt19937_64 rng(42);
  std::vector<mjtNum> jacp(static_cast<size_t>(3 * model_->nv));
  double worst_p = 0.0, worst_j = 0.0;
  for (int trial = 0; trial < 300; ++trial) {
    const JointVector q = randomJoints(rng);
    setJoints(q);
    for (int leg = 0; leg < kNumLegs; ++leg) {
      const int b = foot_body_[static_cast<size_t>(leg)];
      const Vec3 p_mj(data_->xpos[3 * b], data_->xpos[3 * b + 1], data_->xpos[3 * b + 2]);
      const Vec3 p = robot_->footPositionBase(leg, q.segment<3>(3 * leg));
      worst_p = std::max(worst_p, (p - p_mj).norm());
      mj_jacBody(model_.get(), data_.get(), jacp.data(), nullptr, b);
      const Mat3 J = robot_->footJacobianBase(leg, q.segment<3>(3 * leg));
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          worst_j = std::max(worst_j, std::abs(J(r, c) - jacp[static_cast<size_t>(r * model_->nv + dadr_[static_cast<size_t>(3 * leg + c)])]));
    }
  }
  EXPECT_LT(worst_p, 1e-9) << "largest foot position difference to MuJoCo";
  EXPECT_LT(worst_j, 1e-9) << "largest foot Jacobian entry difference to MuJoCo";
}

TEST_F(RobotVsMujoco, CompositeInertiaMatchesMujoco) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const JointVector q = randomJoints(rng);
    setJoints(q);
    Vec3 com;
    Mat3 I;
    robot_->compositeInertia(q, &com, &I);
    // MuJoCo: subtree CoM of the world body, and the sum of body inertias shifted to it.
    const Vec3 com_mj(data_->subtree_com[0], data_->subtree_com[1], data_->subtree_com[2]);
    EXPECT_LT((com - com_mj).norm(), 1e-9);
    Mat3 I_mj = Mat3::Zero();
    for (int b = 1; b < model_->nbody; ++b) {
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(data_->ximat + 9 * b);
      const Vec3 d = Vec3(data_->xipos[3 * b], data_->xipos[3 * b + 1], data_->xipos[3 * b + 2]) - com_mj;
      const Vec3 diag(model_->body_inertia[3 * b], model_->body_inertia[3 * b + 1], model_->body_inertia[3 * b + 2]);
      I_mj += R * diag.asDiagonal() * R.transpose() + model_->body_mass[b] * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    }
    // MuJoCo stores each body inertia diagonalized by an iterative eigen-solver (~1e-7 relative).
    EXPECT_LT((I - I_mj).norm() / I_mj.norm(), 1e-6) << "composite inertia differs from MuJoCo at trial " << trial;
  }
}

TEST_F(RobotVsMujoco, InverseKinematicsRoundTripsInsideTheWorkspace) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int solved = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int leg = trial % kNumLegs;
    LegJoints q = robot_->nominalJoints().segment<3>(3 * leg) + LegJoints(0.15 * u(rng), 0.5 * u(rng), 0.5 * u(rng));
    const Vec3 target = robot_->footPositionBase(leg, q);
    LegJoints q_ik;
    ASSERT_TRUE(robot_->inverseKinematics(leg, target, &q_ik)) << "leg " << leg << " trial " << trial;
    EXPECT_LT((robot_->footPositionBase(leg, q_ik) - target).norm(), 1e-9);
    EXPECT_LT((q_ik - q).norm(), 1e-6) << "IK left the nominal knee branch";
    ++solved;
  }
  EXPECT_EQ(solved, 400);
}

TEST_F(RobotVsMujoco, InverseKinematicsFailsClearlyOutsideTheWorkspace) {
  for (int leg = 0; leg < kNumLegs; ++leg) {
    LegJoints q = LegJoints::Constant(123.0);
    const Vec3 nominal = robot_->srbd().nominal_foot_base[static_cast<size_t>(leg)];
    EXPECT_FALSE(robot_->inverseKinematics(leg, nominal + Vec3(0, 0, -0.5), &q)) << "beyond the leg's length";
    EXPECT_FALSE(robot_->inverseKinematics(leg, robot_->leg(leg).haa_origin, &q)) << "inside the hip";
    EXPECT_FALSE(robot_->inverseKinematics(leg, Vec3(NAN, 0, 0), &q)) << "NaN target";
    EXPECT_EQ(q, LegJoints::Constant(123.0)) << "q must stay untouched on failure";
  }
}

TEST(RobotDescriptionNominal, StanceIsSymmetricAndOnTheGround) {
  const RobotDescription r = RobotDescription::fromUrdfFile(RobotDescription::defaultUrdfPath());
  const auto& s = r.srbd();
  EXPECT_NEAR(s.nominal_foot_base[0].x(), -s.nominal_foot_base[2].x(), 1e-9);
  EXPECT_NEAR(s.nominal_foot_base[0].y(), -s.nominal_foot_base[1].y(), 1e-9);
  EXPECT_NEAR(s.nominal_base_height, -s.nominal_foot_base[0].z() + r.footRadius(), 1e-12);
  EXPECT_GT(s.nominal_base_height, 0.5);
  EXPECT_LT(s.nominal_base_height, 0.65);
  EXPECT_EQ(r.torqueLimits(), JointVector::Constant(80.0));
  EXPECT_EQ(r.velocityLimits(), JointVector::Constant(7.5));
}

// ---- error paths: each names what is wrong ----

namespace {
std::string defaultXml() { return readFile(RobotDescription::defaultUrdfPath()); }

std::string errorOf(const std::string& xml) {
  try {
    RobotDescription::fromUrdfString(xml, "test.urdf");
  } catch (const RobotDescriptionError& e) {
    return e.what();
  }
  return "";
}

void replaceOnce(std::string* s, const std::string& from, const std::string& to) {
  const auto pos = s->find(from);
  ASSERT_NE(pos, std::string::npos) << from;
  s->replace(pos, from.size(), to);
}
}  // namespace

TEST(RobotDescriptionErrors, MissingFile) {
  try {
    RobotDescription::fromUrdfFile("/nonexistent/robot.urdf");
    FAIL() << "expected an error";
  } catch (const RobotDescriptionError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

TEST(RobotDescriptionErrors, NotXml) { EXPECT_NE(errorOf("<robot name='x'><link").find("not a valid URDF"), std::string::npos); }

TEST(RobotDescriptionErrors, MissingJointIsNamed) {
  std::string xml = defaultXml();
  replaceOnce(&xml, "<joint name=\"RH_KFE\" type=\"revolute\">", "<joint name=\"RH_KNEE\" type=\"revolute\">");
  const std::string e = errorOf(xml);
  EXPECT_NE(e.find("RH_KNEE"), std::string::npos) << e;  // the unexpected one is named first
}

TEST(RobotDescriptionErrors, ExtraJointIsNamed) {
  std::string xml = defaultXml();
  replaceOnce(&xml, "</robot>",
              "<link name=\"tail\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>"
              "<joint name=\"TAIL\" type=\"revolute\"><parent link=\"base\"/><child link=\"tail\"/><axis xyz=\"1 0 0\"/>"
              "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint></robot>");
  const std::string e = errorOf(xml);
  EXPECT_NE(e.find("unexpected movable joint 'TAIL'"), std::string::npos) << e;
}

TEST(RobotDescriptionErrors, WrongAxisIsNamed) {
  std::string xml = defaultXml();
  const auto j = xml.find("<joint name=\"LH_HFE\"");
  ASSERT_NE(j, std::string::npos);
  const auto a = xml.find("<axis xyz=\"0 1 0\"/>", j);
  xml.replace(a, std::string("<axis xyz=\"0 1 0\"/>").size(), "<axis xyz=\"0 0 1\"/>");
  const std::string e = errorOf(xml);
  EXPECT_NE(e.find("LH_HFE"), std::string::npos) << e;
  EXPECT_NE(e.find("axis"), std::string::npos) << e;
}

TEST(RobotDescriptionErrors, MissingFootAndLimitsAreNamed) {
  std::string xml = defaultXml();
  replaceOnce(&xml, "<sphere radius=\"0.03\"/>", "<box size=\"0.03 0.03 0.03\"/>");
  EXPECT_NE(errorOf(xml).find("LF_FOOT"), std::string::npos) << errorOf(xml);

  xml = defaultXml();
  const auto j = xml.find("<joint name=\"RF_HFE\"");
  const auto l = xml.find("<limit", j);
  const auto le = xml.find("/>", l);
  xml.erase(l, le + 2 - l);
  const std::string e = errorOf(xml);
  EXPECT_FALSE(e.empty());
  EXPECT_NE(e.find("RF_HFE"), std::string::npos) << e;
}
