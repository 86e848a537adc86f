#include "swing_path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace stride::planner::detail {

namespace {

constexpr double kInf = 1e20;
// Smoothing of the apex row's maximum: it exceeds the true maximum by at most kSmoothMax / 2.
constexpr double kSmoothMax = 0.01;
// Widening of a foot's swing region beyond the line from where it stands to its goal foothold.
constexpr double kReach = 0.2;
constexpr double kScanStep = 0.02;

// Cubic Hermite basis on the unit interval: p(u) = h00 x0 + h10 T v0 + h01 x1 + h11 T v1.
struct Hermite {
  double h00, h10, h01, h11;
};
Hermite hermite(double u) {
  const double u2 = u * u, u3 = u2 * u;
  return {2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2};
}

using Local = Eigen::Matrix<double, 3, foot_var::kForces>;

// A point of the swing (half 0: lift-off to apex, half 1: apex to touchdown) at fraction u of
// its polynomial, its Jacobian D w.r.t. the foot's first kForces local parameters, and the
// bilinear second derivatives d2p / dT_swing d(velocity): velocity column -> coefficient.
struct SwingPoint {
  Vec3 p;
  Local D;
  double cross_xy = 0.0;  // d2p_x / dT dv_apex_x = d2p_y / dT dv_apex_y
  double cross_z = 0.0;   // d2p_z / dT dv_touchdown_z (half 1)
};

SwingPoint swingPoint(const double* b, int half, double u) {
  const Hermite h = hermite(u);
  const double Tp = 0.5 * b[foot_var::kSwingDuration];
  const Eigen::Map<const Vec3> P1(b + foot_var::kStance1Pos), A(b + foot_var::kApexPos), P2(b + foot_var::kStance2Pos);
  const Vec3 vA(b[foot_var::kApexVelXY], b[foot_var::kApexVelXY + 1], 0.0);
  const Vec3 vT(0.0, 0.0, b[foot_var::kTouchdownVz]);
  SwingPoint s;
  s.D.setZero();
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();
  if (half == 0) {
    s.p = h.h00 * P1 + h.h01 * A + Tp * h.h11 * vA;
    s.D.col(foot_var::kSwingDuration) = 0.5 * h.h11 * vA;
    s.D.block<3, 3>(0, foot_var::kStance1Pos) = h.h00 * I3;
    s.D.block<3, 3>(0, foot_var::kApexPos) = h.h01 * I3;
    s.D(0, foot_var::kApexVelXY) = s.D(1, foot_var::kApexVelXY + 1) = Tp * h.h11;
    s.cross_xy = 0.5 * h.h11;
  } else {
    s.p = h.h00 * A + Tp * h.h10 * vA + h.h01 * P2 + Tp * h.h11 * vT;
    s.D.col(foot_var::kSwingDuration) = 0.5 * (h.h10 * vA + h.h11 * vT);
    s.D.block<3, 3>(0, foot_var::kApexPos) = h.h00 * I3;
    s.D.block<3, 3>(0, foot_var::kStance2Pos) = h.h01 * I3;
    s.D(0, foot_var::kApexVelXY) = s.D(1, foot_var::kApexVelXY + 1) = Tp * h.h10;
    s.D(2, foot_var::kTouchdownVz) = Tp * h.h11;
    s.cross_xy = 0.5 * h.h10;
    s.cross_z = 0.5 * h.h11;
  }
  return s;
}

// The touchdown foothold P2 as a point of the same form (its Jacobian is the identity on P2).
SwingPoint footholdPoint(const double* b) {
  SwingPoint s;
  s.p = Eigen::Map<const Vec3>(b + foot_var::kStance2Pos);
  s.D.setZero();
  s.D.block<3, 3>(0, foot_var::kStance2Pos).setIdentity();
  return s;
}

// Smooth maximum of a and b: (a + b)/2 + sqrt(((a - b)/2)^2 + (eps/2)^2), with gradient and Hessian.
struct SmoothMax2 {
  double v;
  Eigen::Vector2d g;
  Eigen::Matrix2d H;
};
SmoothMax2 smoothMax(double a, double b) {
  const double d = 0.5 * (a - b), e = 0.5 * kSmoothMax, q = std::sqrt(d * d + e * e);
  SmoothMax2 s;
  s.v = 0.5 * (a + b) + q;
  s.g = Eigen::Vector2d(0.5 + 0.5 * d / q, 0.5 - 0.5 * d / q);
  const double c = 0.25 * e * e / (q * q * q);
  s.H << c, -c, -c, c;
  return s;
}

// M = smax(smax(a, b), c) with gradient and Hessian over (a, b, c).
struct SmoothMax3 {
  double v;
  Eigen::Vector3d g;
  Eigen::Matrix3d H;
};
SmoothMax3 smoothMax3(double a, double b, double c) {
  const SmoothMax2 m1 = smoothMax(a, b), m2 = smoothMax(m1.v, c);
  SmoothMax3 s;
  s.v = m2.v;
  const Eigen::Vector3d J1(m1.g[0], m1.g[1], 0.0), ec(0.0, 0.0, 1.0);
  s.g = m2.g[0] * J1 + m2.g[1] * ec;
  s.H = m2.H(0, 0) * J1 * J1.transpose() + m2.H(0, 1) * (J1 * ec.transpose() + ec * J1.transpose()) +
        m2.H(1, 1) * ec * ec.transpose();
  s.H.topLeftCorner<2, 2>() += m2.g[0] * m1.H;
  return s;
}

}  // namespace

void SwingPathRows::build(const ProblemLayout& L, const Task& task, const std::array<Vec2, kNumFeet>& goal_footholds) {
  const PlannerParams& p = L.params;
  radius_ = L.model.foot_radius;
  widen_ = radius_ + p.swing_path_margin;
  clearance_ = p.swing_clearance;
  max_apex_ = p.max_apex_height;
  max_acc_ = p.swing_path_max_vertical_acceleration;
  shank_on_ = p.shank_rows && p.shank_knee_offset_z > 0.0;
  shank_radius_ = p.shank_radius;
  shank_widen_ = p.shank_radius + p.swing_path_margin;
  const double yaw = task.start.euler.z();
  const Vec2 heading(std::cos(yaw), std::sin(yaw));
  for (int i = 0; i < kNumFeet; ++i) {
    const double side = i < 2 ? -1.0 : 1.0;  // LF, RF knees behind their feet; LH, RH ahead
    knee_offset_[static_cast<size_t>(i)] << side * p.shank_knee_offset_xy * heading, p.shank_knee_offset_z;
  }
  num_rows_ = 0;
  for (int i = 0; i < kNumFeet; ++i) {
    const FootState& fs = task.feet[static_cast<size_t>(i)];
    const Vec2 from = fs.phase == FootPhase::kSwing ? fs.touchdown_xy : Vec2(fs.position.head<2>());
    const Vec2 to = goal_footholds[static_cast<size_t>(i)];
    const Vec2 lo = from.cwiseMin(to).array() - kReach, hi = from.cwiseMax(to).array() + kReach;
    double hmin = std::numeric_limits<double>::infinity(), hmax = -hmin;
    const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / kScanStep)), ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / kScanStep));
    for (int a = 0; a <= nx; ++a)
      for (int c = 0; c <= ny; ++c) {
        const double h = L.terrain->clearanceSample(lo.x() + a * kScanStep, lo.y() + c * kScanStep, widen_).height;
        hmin = std::min(hmin, h);
        hmax = std::max(hmax, h);
      }
    active_[static_cast<size_t>(i)] = hmax - hmin > p.swing_path_activation;
    if (active(i)) num_rows_ += rowsPerFoot(i);
  }
}

void SwingPathRows::bounds(double* lower, double* upper) const {
  int r = 0;
  for (int i = 0; i < kNumFeet; ++i) {
    if (!active(i)) continue;
    for (int k = 0; k < kPathRows; ++k, ++r) {
      lower[r] = clearance_;
      upper[r] = kInf;
    }
    lower[r] = -kInf;
    upper[r] = max_apex_;
    ++r;
    for (int k = 0; k < 2; ++k, ++r) {  // 6 |dz| - a_max T^2 <= 0 (squared: smooth at dz = 0)
      lower[r] = -kInf;
      upper[r] = 0.0;
    }
    if (!shank(i)) continue;
    for (int k = 0; k < kShankRows; ++k, ++r) {
      lower[r] = clearance_;
      upper[r] = kInf;
    }
  }
}

void SwingPathRows::eval(const ProblemLayout& L, const double* x, int row0, double* g, JacWriter* w) const {
  int row = row0;
  for (int i = 0; i < kNumFeet; ++i) {
    if (!active(i)) continue;
    const FootLayout& f = L.feet[static_cast<size_t>(i)];
    const double* b = x + f.offset;
    // A point above the terrain widened by `widen`: p_z - h(p_xy) - radius.
    auto pointRow = [&](const SwingPoint& s, int half, double widen, double radius) {
      const terrain::HeightSample hs = L.terrain->clearanceSample(s.p.x(), s.p.y(), widen);
      g[row] = s.p.z() - hs.height - radius;
      if (w) {
        const Eigen::RowVector3d dz(-hs.gradient.x(), -hs.gradient.y(), 1.0);
        const Eigen::Matrix<double, 1, foot_var::kForces> J = dz * s.D;
        // The parameters this half moves (its own fixed pattern).
        const int first = half == 0 ? foot_var::kStance1Pos : foot_var::kApexPos;
        const int end = half == 0 ? foot_var::kTouchdownVz : foot_var::kForces;
        w->put(row, f.offset + foot_var::kSwingDuration, J[foot_var::kSwingDuration]);
        for (int l = first; l < end; ++l) w->put(row, f.offset + l, J[l]);
      }
      ++row;
    };
    for (int half = 0; half < 2; ++half)
      for (double u : kFractions) pointRow(swingPoint(b, half, u), half, widen_, radius_);
    // Apex height over the highest of the ground under it and the footholds.
    const int ax = foot_var::kApexPos, p1z = foot_var::kStance1Pos + 2, p2z = foot_var::kStance2Pos + 2;
    const terrain::HeightSample ha = L.terrain->sample(b[ax], b[ax + 1]);
    const SmoothMax3 m = smoothMax3(b[p1z], b[p2z], ha.height + radius_);
    g[row] = b[ax + 2] - m.v;
    if (w) {
      w->put(row, f.offset + p1z, -m.g[0]);
      w->put(row, f.offset + p2z, -m.g[1]);
      w->put(row, f.offset + ax, -m.g[2] * ha.gradient.x());
      w->put(row, f.offset + ax + 1, -m.g[2] * ha.gradient.y());
      w->put(row, f.offset + ax + 2, 1.0);
    }
    ++row;
    // Vertical acceleration of each swing polynomial (Hermite from rest to the apex and back):
    // 6 dz / Tp^2 <= a_max, as 36 dz^2 - a_max^2 Tp^4 <= 0 (either sign of dz), scaled by 1/36.
    const double Tp = 0.5 * b[foot_var::kSwingDuration];
    for (int half = 0; half < 2; ++half) {
      const int end = half == 0 ? p1z : p2z;
      const double dz = b[ax + 2] - b[end];
      const double k = max_acc_ * max_acc_ / 36.0;
      g[row] = dz * dz - k * Tp * Tp * Tp * Tp;
      if (w) {
        w->put(row, f.offset + foot_var::kSwingDuration, -k * 2.0 * Tp * Tp * Tp);  // d/dT = d/dTp / 2
        w->put(row, f.offset + end, -2.0 * dz);
        w->put(row, f.offset + ax + 2, 2.0 * dz);
      }
      ++row;
    }
    if (!shank(i)) continue;
    const Vec3& knee = knee_offset_[static_cast<size_t>(i)];
    for (double lam : kShankFootholdFractions) {
      SwingPoint s = footholdPoint(b);
      s.p += lam * knee;
      pointRow(s, 1, shank_widen_, shank_radius_);
    }
    for (int half = 0; half < 2; ++half)
      for (double u : kFractions) {
        SwingPoint s = swingPoint(b, half, u);
        s.p += kShankPathFraction * knee;
        pointRow(s, half, shank_widen_, shank_radius_);
      }
  }
}

void SwingPathRows::addHessian(const ProblemLayout& L, const double* x, const double* lambda,
                               std::array<Eigen::MatrixXd, kNumFeet>* Hff) const {
  int row = 0;
  for (int i = 0; i < kNumFeet; ++i) {
    if (!active(i)) continue;
    Eigen::MatrixXd& H = (*Hff)[static_cast<size_t>(i)];
    const double* b = x + L.feet[static_cast<size_t>(i)].offset;
    auto sym = [&](int a, int c, double v) {
      H(a, c) += v;
      H(c, a) += v;
    };
    auto pointHessian = [&](const SwingPoint& s, int half, double widen) {
      const double lv = lambda[row++];
      const terrain::HeightSample hs = L.terrain->clearanceSample(s.p.x(), s.p.y(), widen);
      // g = p_z - h(p_xy): -D_xy^T Hh D_xy, plus the bilinear T_swing x velocity terms.
      const Eigen::Matrix<double, 2, foot_var::kForces> Dxy = s.D.topRows<2>();
      H.topLeftCorner<foot_var::kForces, foot_var::kForces>() -= lv * Dxy.transpose() * hs.hessian * Dxy;
      const int cT = foot_var::kSwingDuration;
      sym(cT, foot_var::kApexVelXY, -lv * hs.gradient.x() * s.cross_xy);
      sym(cT, foot_var::kApexVelXY + 1, -lv * hs.gradient.y() * s.cross_xy);
      if (half == 1) sym(cT, foot_var::kTouchdownVz, lv * s.cross_z);
    };
    for (int half = 0; half < 2; ++half)
      for (double u : kFractions) pointHessian(swingPoint(b, half, u), half, widen_);
    const double lv = lambda[row++];
    const int ax = foot_var::kApexPos, p1z = foot_var::kStance1Pos + 2, p2z = foot_var::kStance2Pos + 2;
    const terrain::HeightSample ha = L.terrain->sample(b[ax], b[ax + 1]);
    const SmoothMax3 m = smoothMax3(b[p1z], b[p2z], ha.height + radius_);
    // g = A_z - M(P1z, P2z, h(A_xy) + r): Hessian -Jm^T H_M Jm - dM/dc * Hess h, with Jm from
    // (P1z, P2z, A_x, A_y) to (a, b, c).
    Eigen::Matrix<double, 3, 4> Jm = Eigen::Matrix<double, 3, 4>::Zero();
    Jm(0, 0) = 1.0;
    Jm(1, 1) = 1.0;
    Jm(2, 2) = ha.gradient.x();
    Jm(2, 3) = ha.gradient.y();
    Eigen::Matrix4d Hl = -(Jm.transpose() * m.H * Jm);
    Hl.bottomRightCorner<2, 2>() -= m.g[2] * ha.hessian;
    const int idx[4] = {p1z, p2z, ax, ax + 1};
    for (int a = 0; a < 4; ++a)
      for (int c = 0; c < 4; ++c) H(idx[a], idx[c]) += lv * Hl(a, c);
    const double Tp = 0.5 * b[foot_var::kSwingDuration], k = max_acc_ * max_acc_ / 36.0;
    for (int half = 0; half < 2; ++half) {
      const double la = lambda[row++];
      const int end = half == 0 ? p1z : p2z;
      // dz^2: 2 on (Az, Az), (end, end), -2 across; -k Tp^4: -k 12 Tp^2 / 4 on (T, T).
      H(ax + 2, ax + 2) += 2.0 * la;
      H(end, end) += 2.0 * la;
      H(ax + 2, end) -= 2.0 * la;
      H(end, ax + 2) -= 2.0 * la;
      H(foot_var::kSwingDuration, foot_var::kSwingDuration) -= la * k * 3.0 * Tp * Tp;
    }
    if (!shank(i)) continue;
    const Vec3& knee = knee_offset_[static_cast<size_t>(i)];
    for (double lam : kShankFootholdFractions) {
      SwingPoint s = footholdPoint(b);
      s.p += lam * knee;
      pointHessian(s, 1, shank_widen_);
    }
    for (int half = 0; half < 2; ++half)
      for (double u : kFractions) {
        SwingPoint s = swingPoint(b, half, u);
        s.p += kShankPathFraction * knee;
        pointHessian(s, half, shank_widen_);
      }
  }
}

}  // namespace stride::planner::detail
