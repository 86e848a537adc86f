#include "stride/robot/robot_description.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#ifndef STRIDE_DEFAULT_URDF
#error "STRIDE_DEFAULT_URDF must be defined by the build"
#endif

namespace stride::robot {
namespace {

using Eigen::AngleAxisd;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw RobotDescriptionError("robot description " + source + ": " + what);
}

// urdfdom reports why a parse failed only through console_bridge: collect those lines so the
// error can say what is wrong instead of printing to stderr.
class CollectingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!lines.empty()) lines += "; ";
      lines += text;
    }
  }
  std::string lines;
};

urdf::ModelInterfaceSharedPtr parseCollecting(const std::string& xml, std::string* messages) {
  CollectingOutputHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  console_bridge::restorePreviousOutputHandler();
  *messages = handler.lines;
  return model;
}

Vec3 toVec(const urdf::Vector3& v) { return Vec3(v.x, v.y, v.z); }

Mat3 rotationAbout(const Vec3& axis, double angle) { return AngleAxisd(angle, axis).toRotationMatrix(); }

// Origin translation of a joint whose origin rotation must be identity (stride's frame convention).
Vec3 jointOffset(const std::string& source, const urdf::Joint& j) {
  double r, p, y;
  j.parent_to_joint_origin_transform.rotation.getRPY(r, p, y);
  if (std::abs(r) > 1e-9 || std::abs(p) > 1e-9 || std::abs(y) > 1e-9) {
    fail(source, "joint '" + j.name + "' has a rotated origin (rpy " + std::to_string(r) + " " +
                     std::to_string(p) + " " + std::to_string(y) +
                     "); stride expects every body frame aligned with the base at zero angles");
  }
  return toVec(j.parent_to_joint_origin_transform.position);
}

}  // namespace

std::string RobotDescription::defaultUrdfPath() {
  if (const char* env = std::getenv("STRIDE_URDF")) return env;
  return STRIDE_DEFAULT_URDF;
}

std::string RobotDescription::jointName(int joint_index) {
  if (joint_index < 0 || joint_index >= kNumJoints) throw std::out_of_range("joint index " + std::to_string(joint_index));
  return std::string(kLegNames[static_cast<size_t>(joint_index / kJointsPerLeg)]) + "_" +
         kJointSuffix[static_cast<size_t>(joint_index % kJointsPerLeg)];
}

std::string RobotDescription::footName(int leg) {
  if (leg < 0 || leg >= kNumLegs) throw std::out_of_range("leg index " + std::to_string(leg));
  return std::string(kLegNames[static_cast<size_t>(leg)]) + "_FOOT";
}

RobotDescription RobotDescription::fromUrdfFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  RobotDescription d = fromUrdfString(ss.str(), path);
  d.urdf_path_ = path;
  return d;
}

RobotDescription RobotDescription::fromUrdfString(const std::string& xml, const std::string& source) {
  std::string parser_messages;
  urdf::ModelInterfaceSharedPtr model = parseCollecting(xml, &parser_messages);
  if (!model) fail(source, "not a valid URDF (urdfdom: " + (parser_messages.empty() ? "no detail" : parser_messages) + ")");
  if (!model->getRoot() || model->getRoot()->name != "base") {
    fail(source, "the root link must be 'base' (found '" + (model->getRoot() ? model->getRoot()->name : "") + "')");
  }

  RobotDescription d;
  d.urdf_xml_ = xml;
  d.urdf_path_ = source;

  std::set<std::string> expected;
  for (int i = 0; i < kNumJoints; ++i) expected.insert(jointName(i));
  for (const auto& [name, joint] : model->joints_) {
    const bool movable = joint->type != urdf::Joint::FIXED;
    if (movable && !expected.count(name)) fail(source, "unexpected movable joint '" + name + "'");
  }

  auto inertiaOf = [&](const std::string& link_name) {
    urdf::LinkConstSharedPtr link = model->getLink(link_name);
    if (!link) fail(source, "missing link '" + link_name + "'");
    BodyInertia b;
    if (!link->inertial) fail(source, "link '" + link_name + "' has no <inertial>");
    const auto& in = *link->inertial;
    double r, p, y;
    in.origin.rotation.getRPY(r, p, y);
    Mat3 R = (AngleAxisd(y, Vec3::UnitZ()) * AngleAxisd(p, Vec3::UnitY()) * AngleAxisd(r, Vec3::UnitX())).toRotationMatrix();
    Mat3 I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    if (!(in.mass > 0.0) || !std::isfinite(in.mass)) fail(source, "link '" + link_name + "' has a non-positive mass");
    b.mass = in.mass;
    b.com = toVec(in.origin.position);
    b.inertia = R * I * R.transpose();
    return b;
  };

  d.base_ = inertiaOf("base");
  const std::array<Vec3, kJointsPerLeg> canonical_axes{Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitY()};
  const std::array<const char*, kJointsPerLeg> child_suffix{"HIP", "THIGH", "SHANK"};
  for (int leg = 0; leg < kNumLegs; ++leg) {
    LegGeometry& g = d.legs_[static_cast<size_t>(leg)];
    const std::string ln = kLegNames[static_cast<size_t>(leg)];
    std::string parent = "base";
    std::array<Vec3, kJointsPerLeg> offsets;
    for (int j = 0; j < kJointsPerLeg; ++j) {
      const std::string jn = jointName(kJointsPerLeg * leg + j);
      urdf::JointConstSharedPtr joint = model->getJoint(jn);
      if (!joint) fail(source, "missing joint '" + jn + "'");
      if (joint->type != urdf::Joint::REVOLUTE) fail(source, "joint '" + jn + "' must be revolute");
      const std::string child = ln + "_" + child_suffix[static_cast<size_t>(j)];
      if (joint->parent_link_name != parent || joint->child_link_name != child) {
        fail(source, "joint '" + jn + "' must connect '" + parent + "' -> '" + child + "' (found '" +
                         joint->parent_link_name + "' -> '" + joint->child_link_name + "')");
      }
      const Vec3 axis = toVec(joint->axis);
      if ((axis - canonical_axes[static_cast<size_t>(j)]).norm() > 1e-9) {
        std::ostringstream os;
        os << "joint '" << jn << "' has axis (" << axis.transpose() << "); expected ("
           << canonical_axes[static_cast<size_t>(j)].transpose() << ")";
        fail(source, os.str());
      }
      if (!joint->limits) fail(source, "joint '" + jn + "' has no <limit>");
      JointLimits lim{joint->limits->lower, joint->limits->upper, joint->limits->effort, joint->limits->velocity};
      if (!(lim.upper > lim.lower) || !(lim.effort > 0) || !(lim.velocity > 0)) {
        fail(source, "joint '" + jn + "' has invalid limits (need lower < upper, effort > 0, velocity > 0)");
      }
      g.axis[static_cast<size_t>(j)] = axis;
      g.limits[static_cast<size_t>(j)] = lim;
      offsets[static_cast<size_t>(j)] = jointOffset(source, *joint);
      d.leg_bodies_[static_cast<size_t>(leg)][static_cast<size_t>(j)] = inertiaOf(child);
      parent = child;
    }
    // The foot frame hangs off the shank by a fixed joint; its inertia (if any) joins the shank.
    urdf::LinkConstSharedPtr foot = model->getLink(footName(leg));
    if (!foot || !foot->parent_joint || foot->parent_joint->type != urdf::Joint::FIXED ||
        foot->parent_joint->parent_link_name != parent) {
      fail(source, "missing link '" + footName(leg) + "' fixed to '" + parent + "'");
    }
    double r = 0.0;
    for (const auto& c : foot->collision_array) {
      if (c && c->geometry && c->geometry->type == urdf::Geometry::SPHERE) {
        r = std::static_pointer_cast<urdf::Sphere>(c->geometry)->radius;
      }
    }
    if (!(r > 0.0)) fail(source, "link '" + footName(leg) + "' needs a sphere collision (the contact point)");
    if (leg > 0 && std::abs(r - d.foot_radius_) > 1e-12) fail(source, "foot spheres differ in radius");
    d.foot_radius_ = r;
    if (foot->inertial && foot->inertial->mass > 0) {
      BodyInertia f = inertiaOf(footName(leg));
      f.com += jointOffset(source, *foot->parent_joint);
      BodyInertia& s = d.leg_bodies_[static_cast<size_t>(leg)][2];
      const double m = s.mass + f.mass;
      const Vec3 c = (s.mass * s.com + f.mass * f.com) / m;
      auto shift = [&](const BodyInertia& b) {
        const Vec3 dd = b.com - c;
        return Mat3(b.inertia + b.mass * (dd.squaredNorm() * Mat3::Identity() - dd * dd.transpose()));
      };
      s.inertia = shift(s) + shift(f);
      s.mass = m;
      s.com = c;
    }
    g.haa_origin = offsets[0];
    g.hfe_offset = offsets[1];
    g.kfe_offset = offsets[2];
    g.foot_offset = jointOffset(source, *foot->parent_joint);
  }

  // Nominal stance (ANYmal C's usual standing pose): knees of the front legs point back, hind forward.
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const bool left = (leg == 0 || leg == 2);
    const bool front = (leg < 2);
    d.nominal_q_.segment<3>(3 * leg) << (left ? -0.25 : 0.25), (front ? 0.6 : -0.6), (front ? -0.85 : 0.85);
  }
  for (int i = 0; i < kNumJoints; ++i) {
    const auto& lim = d.legs_[static_cast<size_t>(i / 3)].limits[static_cast<size_t>(i % 3)];
    if (d.nominal_q_[i] < lim.lower || d.nominal_q_[i] > lim.upper) {
      fail(source, "nominal stance violates the limits of joint '" + jointName(i) + "'");
    }
  }

  SrbdParameters& s = d.srbd_;
  d.compositeInertia(d.nominal_q_, &s.com_base, &s.inertia_base);
  s.mass = d.base_.mass;
  for (const auto& leg : d.leg_bodies_)
    for (const auto& b : leg) s.mass += b.mass;
  double lowest = 0.0;
  for (int leg = 0; leg < kNumLegs; ++leg) {
    s.nominal_foot_base[static_cast<size_t>(leg)] = d.footPositionBase(leg, d.nominal_q_.segment<3>(3 * leg));
    lowest = std::min(lowest, s.nominal_foot_base[static_cast<size_t>(leg)].z());
  }
  s.nominal_base_height = -lowest + d.foot_radius_;
  return d;
}

JointVector RobotDescription::lowerLimits() const {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) v[i] = legs_[static_cast<size_t>(i / 3)].limits[static_cast<size_t>(i % 3)].lower;
  return v;
}
JointVector RobotDescription::upperLimits() const {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) v[i] = legs_[static_cast<size_t>(i / 3)].limits[static_cast<size_t>(i % 3)].upper;
  return v;
}
JointVector RobotDescription::torqueLimits() const {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) v[i] = legs_[static_cast<size_t>(i / 3)].limits[static_cast<size_t>(i % 3)].effort;
  return v;
}
JointVector RobotDescription::velocityLimits() const {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i) v[i] = legs_[static_cast<size_t>(i / 3)].limits[static_cast<size_t>(i % 3)].velocity;
  return v;
}

Vec3 RobotDescription::footPositionBase(int leg, const LegJoints& q) const {
  const LegGeometry& g = legs_[static_cast<size_t>(leg)];
  const Mat3 R0 = rotationAbout(g.axis[0], q[0]);
  const Mat3 R01 = R0 * rotationAbout(g.axis[1], q[1]);
  const Mat3 R012 = R01 * rotationAbout(g.axis[2], q[2]);
  return g.haa_origin + R0 * g.hfe_offset + R01 * g.kfe_offset + R012 * g.foot_offset;
}

Mat3 RobotDescription::footJacobianBase(int leg, const LegJoints& q) const {
  const LegGeometry& g = legs_[static_cast<size_t>(leg)];
  const Mat3 R0 = rotationAbout(g.axis[0], q[0]);
  const Mat3 R01 = R0 * rotationAbout(g.axis[1], q[1]);
  const Mat3 R012 = R01 * rotationAbout(g.axis[2], q[2]);
  const Vec3 p_haa = g.haa_origin;
  const Vec3 p_hfe = p_haa + R0 * g.hfe_offset;
  const Vec3 p_kfe = p_hfe + R01 * g.kfe_offset;
  const Vec3 foot = p_kfe + R012 * g.foot_offset;
  Mat3 J;
  J.col(0) = (R0 * g.axis[0]).cross(foot - p_haa);
  J.col(1) = (R01 * g.axis[1]).cross(foot - p_hfe);
  J.col(2) = (R012 * g.axis[2]).cross(foot - p_kfe);
  return J;
}

bool RobotDescription::inverseKinematics(int leg, const Vec3& p_base, LegJoints* q_out, double tol) const {
  if (leg < 0 || leg >= kNumLegs || !p_base.allFinite()) return false;
  const LegGeometry& g = legs_[static_cast<size_t>(leg)];
  const Vec3 d = p_base - g.haa_origin;
  // HAA about x: the chain's y extent in the HAA frame is constant (HFE, KFE rotate about y).
  const double ly = g.hfe_offset.y() + g.kfe_offset.y() + g.foot_offset.y();
  const double r2 = d.y() * d.y() + d.z() * d.z() - ly * ly;
  if (r2 <= 0.0) return false;
  const double vz = -std::sqrt(r2);  // the foot hangs below the hip
  const double q0 = std::atan2(d.z(), d.y()) - std::atan2(vz, ly);
  // Sagittal plane of the HAA frame: (x, z) from HFE to the foot.
  const double sx = d.x() - g.hfe_offset.x();
  const double sz = vz - g.hfe_offset.z();
  const double kx = g.kfe_offset.x(), kz = g.kfe_offset.z();
  const double fx = g.foot_offset.x(), fz = g.foot_offset.z();
  const double A = kx * fx + kz * fz;
  const double B = kx * fz - kz * fx;
  const double C = 0.5 * (sx * sx + sz * sz - (kx * kx + kz * kz) - (fx * fx + fz * fz));
  const double rho = std::hypot(A, B);
  if (std::abs(C) > rho) return false;
  const double base_angle = std::atan2(B, A);
  const double delta = std::acos(C / rho);
  // Knee branch of the nominal stance.
  const double nominal_knee = nominal_q_[3 * leg + 2];
  auto wrap = [](double a) { return std::atan2(std::sin(a), std::cos(a)); };
  const double k1 = wrap(base_angle + delta), k2 = wrap(base_angle - delta);
  const bool k1_same = k1 * nominal_knee > 0.0, k2_same = k2 * nominal_knee > 0.0;
  const double q2 = (k1_same != k2_same) ? (k1_same ? k1 : k2)
                                         : (std::abs(k1 - nominal_knee) <= std::abs(k2 - nominal_knee) ? k1 : k2);
  const double wx = kx + fx * std::cos(q2) + fz * std::sin(q2);
  const double wz = kz - fx * std::sin(q2) + fz * std::cos(q2);
  const double q1 = wrap(std::atan2(sx, sz) - std::atan2(wx, wz));
  LegJoints q(wrap(q0), q1, q2);
  for (int j = 0; j < kJointsPerLeg; ++j) {
    const auto& lim = g.limits[static_cast<size_t>(j)];
    if (q[j] < lim.lower || q[j] > lim.upper) return false;
  }
  if ((footPositionBase(leg, q) - p_base).norm() > tol) return false;
  *q_out = q;
  return true;
}

void RobotDescription::compositeInertia(const JointVector& q, Vec3* com_base, Mat3* inertia) const {
  struct Item {
    double m;
    Vec3 c;
    Mat3 I;
  };
  std::array<Item, 1 + kNumJoints> items;
  items[0] = {base_.mass, base_.com, base_.inertia};
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const LegGeometry& g = legs_[static_cast<size_t>(leg)];
    Mat3 R = Mat3::Identity();
    Vec3 origin = Vec3::Zero();
    const std::array<Vec3, 3> offs{g.haa_origin, g.hfe_offset, g.kfe_offset};
    for (int j = 0; j < kJointsPerLeg; ++j) {
      origin = origin + R * offs[static_cast<size_t>(j)];
      R = R * rotationAbout(g.axis[static_cast<size_t>(j)], q[3 * leg + j]);
      const BodyInertia& b = leg_bodies_[static_cast<size_t>(leg)][static_cast<size_t>(j)];
      items[static_cast<size_t>(1 + 3 * leg + j)] = {b.mass, origin + R * b.com, R * b.inertia * R.transpose()};
    }
  }
  double m = 0.0;
  Vec3 c = Vec3::Zero();
  for (const auto& it : items) {
    m += it.m;
    c += it.m * it.c;
  }
  c /= m;
  Mat3 I = Mat3::Zero();
  for (const auto& it : items) {
    const Vec3 dd = it.c - c;
    I += it.I + it.m * (dd.squaredNorm() * Mat3::Identity() - dd * dd.transpose());
  }
  *com_base = c;
  *inertia = I;
}

}  // namespace stride::robot
