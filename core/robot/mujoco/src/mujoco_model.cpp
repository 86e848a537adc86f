#include <stride/robot/mujoco_model.hpp>

#include <mujoco/mujoco.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>

namespace stride::robot {

namespace {

// Full precision: the URDF's figures must reach the compiled model unrounded.
std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string vec(double a, double b, double c) { return num(a) + " " + num(b) + " " + num(c); }
std::string vec(const urdf::Vector3& v) { return vec(v.x, v.y, v.z); }
std::string quatWxyz(const urdf::Rotation& r) { return num(r.w) + " " + num(r.x) + " " + num(r.y) + " " + num(r.z); }
bool isIdentity(const urdf::Rotation& r) {
  return std::abs(r.w - 1.0) < 1e-15 && std::abs(r.x) < 1e-15 && std::abs(r.y) < 1e-15 && std::abs(r.z) < 1e-15;
}
std::string poseAttrs(const urdf::Pose& p) {
  std::string s = " pos=\"" + vec(p.position) + "\"";
  if (!isIdentity(p.rotation)) s += " quat=\"" + quatWxyz(p.rotation) + "\"";
  return s;
}

// Stride's joint index of a URDF joint name, or -1.
int strideJointIndex(const std::string& name) {
  for (int i = 0; i < kNumJoints; ++i)
    if (RobotDescription::jointName(i) == name) return i;
  return -1;
}

struct XmlWriter {
  const MujocoBuildOptions& opt;
  std::ostringstream out;
  int indent = 0;

  void line(const std::string& s) { out << std::string(static_cast<size_t>(2 * indent), ' ') << s << "\n"; }

  void writeLink(const urdf::Link& link, const urdf::Pose* joint_origin, const urdf::Joint* joint, bool is_root) {
    std::string open = "<body name=\"" + link.name + "\"";
    if (joint_origin) open += poseAttrs(*joint_origin);
    line(open + ">");
    ++indent;
    if (is_root && opt.floating_base) line("<freejoint name=\"base_free\"/>");
    if (link.inertial) {
      const auto& in = *link.inertial;
      std::string s = "<inertial" + poseAttrs(in.origin) + " mass=\"" + num(in.mass) + "\" fullinertia=\"" +
                      num(in.ixx) + " " + num(in.iyy) + " " + num(in.izz) + " " + num(in.ixy) + " " + num(in.ixz) +
                      " " + num(in.iyz) + "\"/>";
      line(s);
    }
    if (joint) writeJoint(*joint);
    int k = 0;
    for (const auto& col : link.collision_array) writeGeom(link, *col, k++);
    if (is_root && opt.imu_sensors) line("<site name=\"imu\" pos=\"0 0 0\" size=\"0.01\"/>");

    // Children in stride's joint order where the names say it (qpos then follows LF RF LH RH),
    // otherwise by name; the MujocoIndex is what callers use either way.
    std::vector<urdf::JointSharedPtr> children = link.child_joints;
    std::stable_sort(children.begin(), children.end(), [](const auto& a, const auto& b) {
      const int ia = strideJointIndex(a->name), ib = strideJointIndex(b->name);
      if (ia != ib) return (ia < 0 ? kNumJoints : ia) < (ib < 0 ? kNumJoints : ib);
      return a->name < b->name;
    });
    for (const auto& j : children) {
      const urdf::Link* child = nullptr;
      for (const auto& c : link.child_links)
        if (c->name == j->child_link_name) child = c.get();
      if (!child) throw MujocoModelError("URDF joint '" + j->name + "': child link '" + j->child_link_name + "' missing");
      const bool articulated = j->type != urdf::Joint::FIXED;
      writeLink(*child, &j->parent_to_joint_origin_transform, articulated ? j.get() : nullptr, false);
    }
    --indent;
    line("</body>");
  }

  void writeJoint(const urdf::Joint& j) {
    if (j.type != urdf::Joint::REVOLUTE && j.type != urdf::Joint::CONTINUOUS)
      throw MujocoModelError("URDF joint '" + j.name + "': only revolute, continuous and fixed joints are supported");
    std::string s = "<joint name=\"" + j.name + "\" type=\"hinge\" pos=\"0 0 0\" axis=\"" + vec(j.axis) + "\"";
    if (j.type == urdf::Joint::REVOLUTE && j.limits)
      s += " limited=\"true\" range=\"" + num(j.limits->lower) + " " + num(j.limits->upper) + "\"";
    else
      s += " limited=\"false\"";
    double damping = opt.joint_damping;
    if (j.dynamics) damping += j.dynamics->damping;
    s += " damping=\"" + num(damping) + "\" armature=\"" + num(opt.joint_armature) + "\"/>";
    line(s);
  }

  void writeGeom(const urdf::Link& link, const urdf::Collision& col, int k) {
    if (!col.geometry) throw MujocoModelError("URDF link '" + link.name + "': collision without geometry");
    const bool foot = link.name.size() > 5 && link.name.compare(link.name.size() - 5, 5, "_FOOT") == 0;
    std::string name = link.name + "/" + (col.name.empty() ? std::to_string(k) : col.name);
    std::string s = "<geom name=\"" + name + "\" class=\"" + (foot ? "foot" : "robot") + "\"" + poseAttrs(col.origin);
    if (link.getParent() == nullptr) s += " rgba=\"0.25 0.25 0.27 1\"";  // the base darker than the legs
    switch (col.geometry->type) {
      case urdf::Geometry::SPHERE: {
        const auto& g = static_cast<const urdf::Sphere&>(*col.geometry);
        s += " type=\"sphere\" size=\"" + num(g.radius) + "\"";
        break;
      }
      case urdf::Geometry::BOX: {
        const auto& g = static_cast<const urdf::Box&>(*col.geometry);
        s += " type=\"box\" size=\"" + vec(g.dim.x / 2, g.dim.y / 2, g.dim.z / 2) + "\"";
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& g = static_cast<const urdf::Cylinder&>(*col.geometry);
        s += " type=\"cylinder\" size=\"" + num(g.radius) + " " + num(g.length / 2) + "\"";
        break;
      }
      default:
        throw MujocoModelError("URDF link '" + link.name + "': collision geometry must be a sphere, box or cylinder");
    }
    line(s + "/>");
  }
};

}  // namespace

bool MujocoIndex::isFootGeom(int geom) const {
  return std::find(foot_geom.begin(), foot_geom.end(), geom) != foot_geom.end();
}

bool MujocoIndex::isRobotGeom(const mjModel* m, int geom) const {
  if (geom < 0 || geom >= m->ngeom) return false;
  const int body = m->geom_bodyid[geom];
  return body > 0 && m->body_rootid[body] == m->body_rootid[base_body];
}

void MjModelDeleter::operator()(mjModel* m) const { mj_deleteModel(m); }
void MjDataDeleter::operator()(mjData* d) const { mj_deleteData(d); }

std::string makeMujocoXml(const RobotDescription& description, const MujocoBuildOptions& opt) {
  urdf::ModelInterfaceSharedPtr urdf_model = urdf::parseURDF(description.urdfXml());
  if (!urdf_model) throw MujocoModelError("URDF '" + description.urdfPath() + "' does not parse");
  const auto root = urdf_model->getRoot();
  if (!root) throw MujocoModelError("URDF '" + description.urdfPath() + "' has no root link");
  for (int i = 0; i < kNumJoints; ++i)
    if (!urdf_model->getJoint(RobotDescription::jointName(i)))
      throw MujocoModelError("URDF '" + description.urdfPath() + "': joint '" + RobotDescription::jointName(i) +
                             "' missing");

  XmlWriter w{opt, {}, 0};
  const std::string friction = num(opt.friction) + " 0.005 0.0001";
  const std::string solref = num(opt.solref[0]) + " " + num(opt.solref[1]);
  std::string solimp;
  for (double v : opt.solimp) solimp += (solimp.empty() ? "" : " ") + num(v);
  // Collision bits: robot geoms type 1, terrain type 2; robot meets terrain (and itself only
  // with self_collision), terrain never meets terrain (so the broadphase drops those pairs early).
  const std::string robot_affinity =
      std::to_string(opt.self_collision ? (kTerrainContype | kRobotContype) : kTerrainContype);
  const std::string robot_type = std::to_string(kRobotContype);
  const std::string terrain_bits = "contype=\"" + std::to_string(kTerrainContype) + "\" conaffinity=\"" +
                                   std::to_string(kTerrainConaffinity) + "\"";

  w.line("<mujoco model=\"" + urdf_model->getName() + "\">");
  ++w.indent;
  w.line("<compiler angle=\"radian\" inertiafromgeom=\"false\" coordinate=\"local\"/>");
  w.line("<option timestep=\"" + num(opt.timestep) + "\" gravity=\"0 0 -9.81\" integrator=\"Euler\"/>");
  w.line("<size njmax=\"2000\" nconmax=\"400\"/>");
  w.line("<visual>");
  w.line("  <global offwidth=\"" + std::to_string(opt.offscreen_width) + "\" offheight=\"" +
         std::to_string(opt.offscreen_height) + "\"/>");
  w.line("  <quality shadowsize=\"4096\"/>");
  w.line("  <headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.5 0.5 0.5\"/>");
  w.line("</visual>");
  w.line("<asset>");
  w.line("  <texture name=\"sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\"0.55 0.7 0.85\" rgb2=\"0.95 0.95 0.95\" "
         "width=\"256\" height=\"256\"/>");
  w.line("  <texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\"0.82 0.82 0.8\" rgb2=\"0.7 0.7 0.68\" "
         "width=\"512\" height=\"512\"/>");
  w.line("  <material name=\"grid\" texture=\"grid\" texrepeat=\"1 1\" texuniform=\"true\"/>");
  w.line("  <material name=\"terrain\" rgba=\"0.55 0.45 0.35 1\"/>");
  w.line("</asset>");
  w.line("<default>");
  w.line("  <geom condim=\"3\" friction=\"" + friction + "\" solref=\"" + solref + "\" solimp=\"" + solimp + "\"/>");
  const std::string robot_group = " group=\"" + std::to_string(kRobotGeomGroup) + "\"";
  w.line("  <default class=\"robot\"><geom" + robot_group + " contype=\"" + robot_type + "\" conaffinity=\"" + robot_affinity +
         "\" rgba=\"0.85 0.45 0.1 1\"/></default>");
  w.line("  <default class=\"foot\"><geom" + robot_group + " contype=\"" + robot_type + "\" conaffinity=\"" + robot_affinity +
         "\" rgba=\"0.1 0.1 0.1 1\"/></default>");
  w.line("  <default class=\"terrain\"><geom group=\"" + std::to_string(kTerrainGeomGroup) + "\" " + terrain_bits +
         " material=\"terrain\"/></default>");
  w.line("</default>");
  w.line("<worldbody>");
  ++w.indent;
  w.line("<light name=\"sun\" directional=\"true\" pos=\"0 0 6\" dir=\"0.3 0.2 -1\" diffuse=\"0.6 0.6 0.6\" "
         "castshadow=\"true\"/>");
  if (opt.ground_plane)
    w.line("<geom name=\"ground\" class=\"terrain\" type=\"plane\" size=\"100 100 0.1\" material=\"grid\"/>");
  // Terrain boxes go into static bodies by 0.5 m cells of their centres: MuJoCo's broadphase
  // prunes by body bounding boxes, so a foot then meets the few boxes of nearby cells instead
  // of every box of the world body (a 660-box stepping course ran 12x slower in one body).
  std::map<std::pair<long, long>, std::vector<size_t>> cells;
  for (size_t b = 0; b < opt.boxes.size(); ++b) {
    const TerrainBox& box = opt.boxes[b];
    if (!(box.size.array() > 0.0).all() || !box.center.allFinite() || !std::isfinite(box.yaw))
      throw MujocoModelError("terrain box " + std::to_string(b) + ": size must be positive and values finite");
    cells[{std::lround(std::floor(box.center.x() / 0.5)), std::lround(std::floor(box.center.y() / 0.5))}].push_back(b);
  }
  int cell_index = 0;
  for (const auto& [cell, members] : cells) {
    w.line("<body name=\"terrain_cell_" + std::to_string(cell_index++) + "\" pos=\"0 0 0\">");
    for (size_t b : members) {
      const TerrainBox& box = opt.boxes[b];
      const double h = 0.5 * box.yaw;
      w.line("  <geom name=\"terrain_box_" + std::to_string(b) + "\" class=\"terrain\" type=\"box\" pos=\"" +
             vec(box.center.x(), box.center.y(), box.center.z()) + "\" quat=\"" + num(std::cos(h)) + " 0 0 " +
             num(std::sin(h)) + "\" size=\"" + vec(box.size.x() / 2, box.size.y() / 2, box.size.z() / 2) + "\"/>");
    }
    w.line("</body>");
  }
  // Floating base starts at its straight-leg height above z = 0 (qpos0 must not be inside the floor).
  urdf::Pose root_pose;
  if (opt.floating_base) {
    const LegGeometry& g = description.leg(0);
    const double straight = -(g.haa_origin.z() + g.hfe_offset.z() + g.kfe_offset.z() + g.foot_offset.z());
    root_pose.position.z = straight + description.footRadius();
  }
  w.writeLink(*root, &root_pose, nullptr, true);
  --w.indent;
  w.line("</worldbody>");
  if (opt.actuators) {
    w.line("<actuator>");
    for (int i = 0; i < kNumJoints; ++i) {
      const std::string n = RobotDescription::jointName(i);
      const auto j = urdf_model->getJoint(n);
      const double effort = (j->limits && j->limits->effort > 0) ? j->limits->effort : 80.0;
      w.line("  <motor name=\"" + n + "\" joint=\"" + n + "\" gear=\"1\" ctrllimited=\"true\" ctrlrange=\"" +
             num(-effort) + " " + num(effort) + "\"/>");
    }
    w.line("</actuator>");
  }
  if (opt.imu_sensors) {
    w.line("<sensor>");
    w.line("  <framequat name=\"imu_quat\" objtype=\"site\" objname=\"imu\"/>");
    w.line("  <gyro name=\"imu_gyro\" site=\"imu\"/>");
    w.line("  <accelerometer name=\"imu_acc\" site=\"imu\"/>");
    w.line("</sensor>");
  }
  --w.indent;
  w.line("</mujoco>");
  return w.out.str();
}

MujocoModel MujocoModel::build(const RobotDescription& description, const MujocoBuildOptions& options) {
  MujocoModel result;
  result.options_ = options;
  result.xml_ = makeMujocoXml(description, options);

  // Compile from memory. mjVFS is about 2 MB of fixed arrays: heap, not stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "stride_robot.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(result.xml_.size())) != 0)
    throw MujocoModelError("MuJoCo VFS: could not allocate the model file");
  const int file = mj_findFileVFS(vfs.get(), kName);
  std::memcpy(vfs->filedata[file], result.xml_.data(), result.xml_.size());
  char err[1024] = {0};
  mjModel* m = mj_loadXML(kName, vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!m) throw MujocoModelError(std::string("MuJoCo could not compile the robot model: ") + err);
  result.model_.reset(m);

  MujocoIndex& ix = result.index_;
  auto need = [&](int type, const std::string& name) {
    const int id = mj_name2id(m, type, name.c_str());
    if (id < 0) throw MujocoModelError("compiled MuJoCo model lacks '" + name + "'");
    return id;
  };
  const urdf::ModelInterfaceSharedPtr urdf_model = urdf::parseURDF(description.urdfXml());
  ix.base_body = need(mjOBJ_BODY, urdf_model->getRoot()->name);
  if (options.floating_base) {
    const int free_joint = need(mjOBJ_JOINT, "base_free");
    ix.base_qpos_adr = m->jnt_qposadr[free_joint];
    ix.base_dof_adr = m->jnt_dofadr[free_joint];
  }
  for (int i = 0; i < kNumJoints; ++i) {
    const std::string n = RobotDescription::jointName(i);
    ix.joint_id[static_cast<size_t>(i)] = need(mjOBJ_JOINT, n);
    ix.qpos_adr[static_cast<size_t>(i)] = m->jnt_qposadr[ix.joint_id[static_cast<size_t>(i)]];
    ix.dof_adr[static_cast<size_t>(i)] = m->jnt_dofadr[ix.joint_id[static_cast<size_t>(i)]];
    ix.actuator_id[static_cast<size_t>(i)] = options.actuators ? need(mjOBJ_ACTUATOR, n) : -1;
  }
  for (int leg = 0; leg < kNumLegs; ++leg) {
    const int body = need(mjOBJ_BODY, RobotDescription::footName(leg));
    ix.foot_body[static_cast<size_t>(leg)] = body;
    int geom = -1;
    for (int g = 0; g < m->ngeom; ++g)
      if (m->geom_bodyid[g] == body && m->geom_type[g] == mjGEOM_SPHERE) geom = g;
    if (geom < 0) throw MujocoModelError("foot body '" + RobotDescription::footName(leg) + "' has no sphere geom");
    ix.foot_geom[static_cast<size_t>(leg)] = geom;
  }
  if (options.ground_plane) ix.ground_geom = need(mjOBJ_GEOM, "ground");
  for (size_t b = 0; b < options.boxes.size(); ++b)
    ix.terrain_geoms.push_back(need(mjOBJ_GEOM, "terrain_box_" + std::to_string(b)));
  if (options.imu_sensors) {
    ix.imu_site = need(mjOBJ_SITE, "imu");
    ix.imu_quat_adr = m->sensor_adr[need(mjOBJ_SENSOR, "imu_quat")];
    ix.imu_gyro_adr = m->sensor_adr[need(mjOBJ_SENSOR, "imu_gyro")];
    ix.imu_acc_adr = m->sensor_adr[need(mjOBJ_SENSOR, "imu_acc")];
  }
  return result;
}

MjDataPtr MujocoModel::makeData() const { return MjDataPtr(mj_makeData(model_.get())); }

void MujocoModel::setJoints(mjData* d, const JointVector& q, const JointVector& qd) const {
  for (int i = 0; i < kNumJoints; ++i) {
    d->qpos[index_.qpos_adr[static_cast<size_t>(i)]] = q[i];
    d->qvel[index_.dof_adr[static_cast<size_t>(i)]] = qd[i];
  }
}

JointVector MujocoModel::jointPositions(const mjData* d) const {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = d->qpos[index_.qpos_adr[static_cast<size_t>(i)]];
  return q;
}

JointVector MujocoModel::jointVelocities(const mjData* d) const {
  JointVector qd;
  for (int i = 0; i < kNumJoints; ++i) qd[i] = d->qvel[index_.dof_adr[static_cast<size_t>(i)]];
  return qd;
}

void MujocoModel::setBase(mjData* d, const Vec3& pos, const Eigen::Quaterniond& quat, const Vec3& lin_vel_world,
                          const Vec3& ang_vel_base) const {
  if (index_.base_qpos_adr < 0) throw MujocoModelError("setBase: the model has no floating base");
  const Eigen::Quaterniond qn = quat.normalized();
  double* qp = d->qpos + index_.base_qpos_adr;
  qp[0] = pos.x();
  qp[1] = pos.y();
  qp[2] = pos.z();
  qp[3] = qn.w();
  qp[4] = qn.x();
  qp[5] = qn.y();
  qp[6] = qn.z();
  double* qv = d->qvel + index_.base_dof_adr;
  for (int k = 0; k < 3; ++k) {
    qv[k] = lin_vel_world[k];
    qv[3 + k] = ang_vel_base[k];
  }
}

Vec3 MujocoModel::basePosition(const mjData* d) const {
  if (index_.base_qpos_adr < 0) return Vec3::Zero();
  const double* qp = d->qpos + index_.base_qpos_adr;
  return Vec3(qp[0], qp[1], qp[2]);
}

Eigen::Quaterniond MujocoModel::baseQuaternion(const mjData* d) const {
  if (index_.base_qpos_adr < 0) return Eigen::Quaterniond::Identity();
  const double* qp = d->qpos + index_.base_qpos_adr;
  return Eigen::Quaterniond(qp[3], qp[4], qp[5], qp[6]);
}

}  // namespace stride::robot
