// Hermite polynomials and phase-based splines against finite differences: time derivatives,
// Jacobians w.r.t. node values and phase durations (the remainder phase included), Hessians.
#include <stride/spline/phase_spline.hpp>

#include <gtest/gtest.h>

#include <random>

using namespace stride::spline;

namespace {
double value(const HermiteWeights& w) { return w.apply<double>(0.3, -1.2, 0.8, 0.5); }
}  // namespace

TEST(Hermite, EndpointsAndTimeDerivatives) {
  const double T = 0.37;
  EXPECT_NEAR(value(hermiteBasis(0, T).pos), 0.3, 1e-14);
  EXPECT_NEAR(value(hermiteBasis(0, T).vel), -1.2, 1e-14);
  EXPECT_NEAR(value(hermiteBasis(T, T).pos), 0.8, 1e-14);
  EXPECT_NEAR(value(hermiteBasis(T, T).vel), 0.5, 1e-14);
  const double h = 1e-6;
  for (double s : {0.0, 0.05, 0.2, 0.37}) {
    const HermiteBasis b = hermiteBasis(s, T), bp = hermiteBasis(s + h, T), bm = hermiteBasis(s - h, T);
    EXPECT_NEAR(value(b.vel), (value(bp.pos) - value(bm.pos)) / (2 * h), 1e-7);
    EXPECT_NEAR(value(b.acc), (value(bp.vel) - value(bm.vel)) / (2 * h), 1e-6);
    EXPECT_NEAR(value(b.jerk), (value(bp.acc) - value(bm.acc)) / (2 * h), 1e-5);
    const HermiteBasis tp = hermiteBasis(s, T + h), tm = hermiteBasis(s, T - h);
    EXPECT_NEAR(value(b.pos_dT), (value(tp.pos) - value(tm.pos)) / (2 * h), 1e-6);
    EXPECT_NEAR(value(b.vel_dT), (value(tp.vel) - value(tm.vel)) / (2 * h), 1e-5);
    EXPECT_NEAR(value(b.acc_dT), (value(tp.acc) - value(tm.acc)) / (2 * h), 1e-4);
    EXPECT_NEAR(value(b.pos_dTdT), (value(tp.pos_dT) - value(tm.pos_dT)) / (2 * h), 1e-4);
  }
}

namespace {
// A foot-like spline: stance, swing (2 polys), stance taking the remainder, over 12 parameters:
// [T0, T1, P1 (3), apex (3), apex v (3), P2 (3)]... plus a constant node.
PhaseSpline makeSpline() {
  std::vector<SplineNode> nodes(4);
  for (int d = 0; d < 3; ++d) {
    nodes[0].value_param[d] = 2 + d;
    nodes[1].value_param[d] = 5 + d;
    nodes[1].deriv_param[d] = 8 + d;
    nodes[2].value_param[d] = 11 + d;
    nodes[3].value_param[d] = 11 + d;
  }
  nodes[2].deriv_const = Eigen::Vector3d(0, 0, -0.3);
  std::vector<PhaseSpline::Phase> ph(3);
  ph[0] = {0, true, {{0, 0}, {0, 0}}};
  ph[1] = {1, false, {{0, 1}, {1, 2}}};
  ph[2] = {PhaseSpline::kRemainder, true, {{3, 3}}};
  return PhaseSpline(-0.1, 1.2, ph, nodes, 14);
}
}  // namespace

TEST(PhaseSpline, JacobianAndHessianMatchFiniteDifferences) {
  const PhaseSpline sp = makeSpline();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<double> p(14);
    for (auto& v : p) v = u(rng);
    p[0] = 0.35 + 0.2 * u(rng);
    p[1] = 0.3 + 0.1 * u(rng);
    const double t = -0.1 + 1.3 * (0.5 + u(rng));
    PhaseSpline::Eval e = sp.makeEval(), ep = sp.makeEval(), em = sp.makeEval();
    sp.evaluate(p.data(), t, &e);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(14, 14);
    const Eigen::Vector3d w(0.7, -1.1, 0.4);
    sp.addWeightedHessian(p.data(), t, w, &H);
    const double h = 1e-6;
    for (int j = 0; j < 14; ++j) {
      auto q = p;
      q[j] += h;
      sp.evaluate(q.data(), t, &ep);
      q[j] -= 2 * h;
      sp.evaluate(q.data(), t, &em);
      if (ep.phase != em.phase || ep.poly != em.poly) continue;  // a kink at a switch
      EXPECT_NEAR(e.dpos.col(j).norm(), ((ep.pos - em.pos) / (2 * h)).norm(), 1e-6);
      EXPECT_LE((e.dpos.col(j) - (ep.pos - em.pos) / (2 * h)).norm(), 1e-6) << "param " << j << " t " << t;
      EXPECT_LE((e.dvel.col(j) - (ep.vel - em.vel) / (2 * h)).norm(), 1e-5) << "param " << j;
      EXPECT_LE((e.dacc.col(j) - (ep.acc - em.acc) / (2 * h)).norm(), 1e-4) << "param " << j;
      const Eigen::VectorXd fd = (w.transpose() * (ep.dpos - em.dpos)).transpose() / (2 * h);
      EXPECT_LE((H.col(j) - fd).norm(), 1e-5 * std::max(1.0, fd.norm())) << "Hessian column " << j;
    }
    // Time derivatives.
    sp.evaluate(p.data(), t + h, &ep, false);
    sp.evaluate(p.data(), t - h, &em, false);
    if (ep.phase == em.phase && ep.poly == em.poly) {
      EXPECT_LE((e.vel - (ep.pos - em.pos) / (2 * h)).norm(), 1e-6);
      EXPECT_LE((e.acc - (ep.vel - em.vel) / (2 * h)).norm(), 1e-5);
    }
  }
}

TEST(PhaseSpline, RemainderPhaseEndsWithTheWindow) {
  const PhaseSpline sp = makeSpline();
  std::vector<double> p(14, 0.1);
  p[0] = 0.4;
  p[1] = 0.3;
  EXPECT_NEAR(sp.phaseDuration(p.data(), 2), 1.3 - 0.7, 1e-12);
  EXPECT_NEAR(sp.phaseStart(p.data(), 2), -0.1 + 0.7, 1e-12);
  PhaseSpline::Eval e = sp.makeEval();
  sp.evaluate(p.data(), 1.2, &e);
  EXPECT_EQ(e.phase, 2);
}

TEST(PhaseSpline, RejectsBadLayouts) {
  std::vector<SplineNode> nodes(1);
  std::vector<PhaseSpline::Phase> ph(1);
  ph[0] = {0, true, {{0, 0}}};  // the last phase must be the remainder
  EXPECT_THROW(PhaseSpline(0, 1, ph, nodes, 2), std::invalid_argument);
  ph[0] = {PhaseSpline::kRemainder, true, {{0, 3}}};  // node out of range
  EXPECT_THROW(PhaseSpline(0, 1, ph, nodes, 2), std::invalid_argument);
  ph[0] = {PhaseSpline::kRemainder, true, {{0, 0}}};
  EXPECT_THROW(PhaseSpline(1, 1, ph, nodes, 2), std::invalid_argument);  // empty window
}

TEST(NodeSpline, InterpolatesNodesWithC1Continuity) {
  const NodeSpline ns(3, 0.1, 0, 3, 6);
  std::vector<double> p(24);
  for (size_t i = 0; i < p.size(); ++i) p[i] = std::sin(1.3 * i);
  NodeSpline::Eval a, b;
  ns.evaluate(p.data(), 0.1 - 1e-12, &a);
  ns.evaluate(p.data(), 0.1 + 1e-12, &b);
  EXPECT_LE((a.pos - b.pos).norm(), 1e-9);
  EXPECT_LE((a.vel - b.vel).norm(), 1e-7);
  EXPECT_NEAR(b.pos.x(), p[6], 1e-9);
  EXPECT_NEAR(b.vel.x(), p[9], 1e-9);
}
