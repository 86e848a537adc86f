#pragma once
// ZYX Euler angles theta = (roll, pitch, yaw): R = Rz(yaw) Ry(pitch) Rx(roll). World angular
// velocity w = M(theta) dtheta/dt (singular at pitch = +-pi/2). Templated on the scalar so the
// SRBD kernel can be differentiated exactly by forward-mode dual numbers.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace stride::planner::euler {

template <typename T>
using V3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using M3 = Eigen::Matrix<T, 3, 3>;

template <typename T>
M3<T> rotation(const V3<T>& th) {
  using std::cos;
  using std::sin;
  const T cr = cos(th[0]), sr = sin(th[0]), cp = cos(th[1]), sp = sin(th[1]), cy = cos(th[2]), sy = sin(th[2]);
  M3<T> R;
  R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
       sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
       -sp, cp * sr, cp * cr;
  return R;
}

// dR / d theta_k.
inline Eigen::Matrix3d rotationDerivative(const Eigen::Vector3d& th, int k) {
  const double cr = std::cos(th[0]), sr = std::sin(th[0]), cp = std::cos(th[1]), sp = std::sin(th[1]),
               cy = std::cos(th[2]), sy = std::sin(th[2]);
  Eigen::Matrix3d D;
  if (k == 0) {
    D << 0, cy * sp * cr + sy * sr, -cy * sp * sr + sy * cr,
         0, sy * sp * cr - cy * sr, -sy * sp * sr - cy * cr,
         0, cp * cr, -cp * sr;
  } else if (k == 1) {
    D << -cy * sp, cy * cp * sr, cy * cp * cr,
         -sy * sp, sy * cp * sr, sy * cp * cr,
         -cp, -sp * sr, -sp * cr;
  } else {
    D << -sy * cp, -sy * sp * sr - cy * cr, -sy * sp * cr + cy * sr,
         cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
         0, 0, 0;
  }
  return D;
}

// w = M(theta) dtheta/dt, columns: roll, pitch, yaw axes in the world.
template <typename T>
M3<T> rateMatrix(const V3<T>& th) {
  using std::cos;
  using std::sin;
  const T cp = cos(th[1]), sp = sin(th[1]), cy = cos(th[2]), sy = sin(th[2]);
  M3<T> M;
  M << cy * cp, -sy, T(0),
       sy * cp, cy, T(0),
       -sp, T(0), T(1);
  return M;
}

// dM/dt = sum_k dM/dtheta_k * dtheta_k/dt.
template <typename T>
M3<T> rateMatrixDot(const V3<T>& th, const V3<T>& thd) {
  using std::cos;
  using std::sin;
  const T cp = cos(th[1]), sp = sin(th[1]), cy = cos(th[2]), sy = sin(th[2]);
  const T pd = thd[1], yd = thd[2];
  M3<T> Md;
  Md << -cy * sp * pd - sy * cp * yd, -cy * yd, T(0),
        -sy * sp * pd + cy * cp * yd, -sy * yd, T(0),
        -cp * pd, T(0), T(0);
  return Md;
}

}  // namespace stride::planner::euler
