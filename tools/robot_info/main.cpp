// stride_robot_info: loads the robot description and prints its figures and a kinematics check
// (FK -> IK round trip at the nominal stance and at random reachable points) as JSON.
#include <stride/robot/robot_description.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <random>

using stride::robot::RobotDescription;

int main(int argc, char** argv) {
  std::string path = RobotDescription::defaultUrdfPath();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--urdf" && i + 1 < argc) {
      path = argv[++i];
    } else if (a == "--help" || a == "-h") {
      std::cout << "usage: stride_robot_info [--urdf PATH]\n";
      return 0;
    } else {
      std::cerr << "stride_robot_info: unknown option '" << a << "' (try --help)\n";
      return 2;
    }
  }
  try {
    const RobotDescription robot = RobotDescription::fromUrdfFile(path);
    const auto& s = robot.srbd();
    nlohmann::json j;
    j["what"] = "robot description figures and a kinematics round-trip check";
    j["urdf"] = path;
    j["mass_kg"] = s.mass;
    j["com_base_m"] = {s.com_base.x(), s.com_base.y(), s.com_base.z()};
    j["inertia_base_kgm2"] = {{s.inertia_base(0, 0), s.inertia_base(0, 1), s.inertia_base(0, 2)},
                              {s.inertia_base(1, 0), s.inertia_base(1, 1), s.inertia_base(1, 2)},
                              {s.inertia_base(2, 0), s.inertia_base(2, 1), s.inertia_base(2, 2)}};
    j["nominal_base_height_m"] = s.nominal_base_height;
    j["foot_radius_m"] = robot.footRadius();
    std::mt19937_64 rng(1);
    double worst = 0.0;
    int trials = 0, solved = 0;
    for (int leg = 0; leg < stride::robot::kNumLegs; ++leg) {
      const auto& p = s.nominal_foot_base[static_cast<size_t>(leg)];
      j["nominal_feet_base_m"][stride::robot::kLegNames[static_cast<size_t>(leg)]] = {p.x(), p.y(), p.z()};
      std::uniform_real_distribution<double> u(-0.4, 0.4);
      for (int k = 0; k < 200; ++k) {
        stride::robot::LegJoints q = robot.nominalJoints().segment<3>(3 * leg);
        q += stride::robot::LegJoints(u(rng) * 0.5, u(rng), u(rng));
        const auto target = robot.footPositionBase(leg, q);
        stride::robot::LegJoints q_ik;
        ++trials;
        if (robot.inverseKinematics(leg, target, &q_ik, 1e-6)) {
          ++solved;
          worst = std::max(worst, (robot.footPositionBase(leg, q_ik) - target).norm());
        }
      }
    }
    j["ik_round_trip"] = {{"trials", trials}, {"solved", solved}, {"max_position_error_m", worst}};
    std::cout << j.dump() << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "stride_robot_info: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
