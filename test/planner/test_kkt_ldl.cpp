// The planner's KKT LDL^T (kkt_ldl.hpp) against dense Eigen on Ipopt-like augmented systems:
// solutions, inertia, singular Jacobians, workspace sizing; then through Ipopt against MUMPS.
#include <stride/planner/kkt_ldl.hpp>
#include <stride/planner/solver.hpp>

#include "planner_test_util.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace {

struct Triplets {
  int n = 0;
  std::vector<int> irn, jcn;  // 1-based
  std::vector<double> a;
  void add(int r, int c, double v) {
    irn.push_back(r + 1);
    jcn.push_back(c + 1);
    a.push_back(v);
  }
  Eigen::MatrixXd dense() const {
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n, n);
    for (size_t k = 0; k < a.size(); ++k) {
      const int r = irn[k] - 1, c = jcn[k] - 1;
      K(r, c) += a[k];
      if (r != c) K(c, r) += a[k];
    }
    return K;
  }
};

// [H J'; J -delta I] in lower-triangle triplets (some upper, one duplicate, explicit zeros), H
// diagonal with entries over many decades (barrier terms), or indefinite when asked.
Triplets makeKkt(int nx, int m, std::mt19937& rng, double delta_c, bool indefinite_h, bool duplicate_row) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), e(-3.0, 6.0);
  Triplets T;
  T.n = nx + m;
  for (int i = 0; i < nx; ++i) T.add(i, i, std::pow(10.0, e(rng)) * (indefinite_h && i % 7 == 3 ? -1.0 : 1.0));
  if (indefinite_h)
    for (int i = 0; i + 1 < nx; i += 3) T.add(i + 1, i, 50.0 * u(rng));
  for (int r = 0; r < m; ++r) {
    const int row = nx + r;
    T.add(row, row, -delta_c);
    std::vector<int> cols;
    if (duplicate_row && r == m - 1) {
      // The same entries as row 0: a rank-deficient Jacobian.
      const size_t existing = T.a.size();
      for (size_t k = 0; k < existing; ++k) {
        if (T.irn[k] - 1 == nx && T.jcn[k] - 1 < nx) T.add(row, T.jcn[k] - 1, T.a[k]);
        if (T.jcn[k] - 1 == nx && T.irn[k] - 1 < nx) T.add(row, T.irn[k] - 1, T.a[k]);
      }
      continue;
    }
    for (int k = 0; k < 4; ++k) cols.push_back(static_cast<int>((r * 3 + k * 11 + rng() % 5) % nx));
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
    for (size_t k = 0; k < cols.size(); ++k) {
      const double v = 10.0 * u(rng);
      if (k % 2 == 0) T.add(row, cols[k], v);  // lower triangle
      else T.add(cols[k], row, v);             // upper triangle: the same entry
    }
    T.add(row, cols[0], 0.0);  // an explicit zero / duplicate of an existing entry
  }
  return T;
}

struct Factor {
  std::vector<int> iw, ikeep;
  std::vector<double> a;
  int la = 0, liw = 0, maxfrt = 0, nsteps = 0;
  int info[20] = {0};
};

// The calling sequence Ipopt's MA27 interface uses, growing the arrays as asked.
Factor factorize(Triplets T, double size_factor = 5.0) {
  Factor F;
  int icntl[30];
  double cntl[5];
  stride_kkt_ldl_init(icntl, cntl);
  int n = T.n, nz = static_cast<int>(T.a.size());
  F.ikeep.resize(3 * static_cast<size_t>(n));
  std::vector<int> iw(2 * (2 * static_cast<size_t>(nz) + 3 * n + 1)), iw1(2 * static_cast<size_t>(n));
  int liw = static_cast<int>(iw.size()), iflag = 0;
  double ops = 0.0;
  stride_kkt_ldl_analyse(&n, &nz, T.irn.data(), T.jcn.data(), iw.data(), &liw, F.ikeep.data(), iw1.data(), &F.nsteps,
                         &iflag, icntl, cntl, F.info, &ops);
  EXPECT_EQ(F.info[0], 0);
  F.liw = std::max(1, static_cast<int>(size_factor * F.info[5]));
  F.la = std::max(nz, static_cast<int>(size_factor * F.info[4]));
  for (int attempt = 0; attempt < 5; ++attempt) {
    F.iw.assign(static_cast<size_t>(F.liw), 0);
    F.a.assign(static_cast<size_t>(F.la), 0.0);
    std::copy(T.a.begin(), T.a.end(), F.a.begin());
    stride_kkt_ldl_factor(&n, &nz, T.irn.data(), T.jcn.data(), F.a.data(), &F.la, F.iw.data(), &F.liw, F.ikeep.data(),
                          &F.nsteps, &F.maxfrt, iw1.data(), icntl, cntl, F.info);
    if (F.info[0] == -3) F.liw = 2 * F.info[1];
    else if (F.info[0] == -4) F.la = 2 * F.info[1];
    else break;
  }
  return F;
}

Eigen::VectorXd solveWith(Factor& F, int n, const Eigen::VectorXd& b) {
  Eigen::VectorXd x = b;
  std::vector<double> w(static_cast<size_t>(F.maxfrt));
  std::vector<int> iw1(static_cast<size_t>(F.nsteps));
  int icntl[30] = {0}, info[20] = {0};
  stride_kkt_ldl_solve(&n, F.a.data(), &F.la, F.iw.data(), &F.liw, w.data(), &F.maxfrt, x.data(), iw1.data(), &F.nsteps,
                       icntl, info);
  EXPECT_EQ(info[0], 0);
  return x;
}

int negativeEigenvalues(const Eigen::MatrixXd& K) {
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(K).eigenvalues();
  return static_cast<int>((ev.array() < 0.0).count());
}

TEST(KktLdl, SolvesQuasiDefiniteSystemsAndCountsTheirInertia) {
  std::mt19937 rng(7);
  for (double delta_c : {0.0, 1e-8}) {
    for (int trial = 0; trial < 20; ++trial) {
      const int nx = 30 + trial, m = 12 + trial / 2;
      const Triplets T = makeKkt(nx, m, rng, delta_c, false, false);
      Factor F = factorize(T);
      ASSERT_EQ(F.info[0], 0) << "trial " << trial;
      const Eigen::MatrixXd K = T.dense();
      EXPECT_EQ(F.info[14], m) << "negative pivots = number of constraints";
      EXPECT_EQ(F.info[14], negativeEigenvalues(K));
      const Eigen::VectorXd b = Eigen::VectorXd::Random(T.n);
      const Eigen::VectorXd x = solveWith(F, T.n, b);
      const Eigen::VectorXd x_ref = K.fullPivLu().solve(b);
      EXPECT_LE((K * x - b).norm(), 1e-9 * (K.norm() * x.norm() + b.norm())) << "trial " << trial;
      EXPECT_LE((x - x_ref).norm(), 1e-6 * x_ref.norm()) << "trial " << trial;
    }
  }
}

TEST(KktLdl, RefactorsNewValuesOnTheSamePatternInPlace) {
  // Ipopt keeps the arrays between factorizations: the second and later ones reuse the symbolic
  // work cached in them and must still solve the new matrix.
  std::mt19937 rng(17);
  Triplets T = makeKkt(40, 16, rng, 0.0, false, false);
  Factor F = factorize(T);
  ASSERT_EQ(F.info[0], 0);
  int icntl[30];
  double cntl[5];
  stride_kkt_ldl_init(icntl, cntl);
  int n = T.n, nz = static_cast<int>(T.a.size());
  std::vector<int> iw1(2 * static_cast<size_t>(n));
  std::uniform_real_distribution<double> scale(0.5, 2.0);
  for (int round = 0; round < 5; ++round) {
    for (size_t k = 0; k < T.a.size(); ++k)
      if (T.irn[k] == T.jcn[k] && T.a[k] > 0.0) T.a[k] *= scale(rng) * (round == 3 ? 1e6 : 1.0);  // barrier terms move
      else if (T.irn[k] != T.jcn[k]) T.a[k] *= scale(rng);
    std::copy(T.a.begin(), T.a.end(), F.a.begin());
    stride_kkt_ldl_factor(&n, &nz, T.irn.data(), T.jcn.data(), F.a.data(), &F.la, F.iw.data(), &F.liw, F.ikeep.data(),
                          &F.nsteps, &F.maxfrt, iw1.data(), icntl, cntl, F.info);
    ASSERT_EQ(F.info[0], 0) << "round " << round;
    EXPECT_EQ(F.info[14], 16);
    const Eigen::MatrixXd K = T.dense();
    const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    const Eigen::VectorXd x = solveWith(F, n, b);
    EXPECT_LE((K * x - b).norm(), 1e-9 * (K.norm() * x.norm() + b.norm())) << "round " << round;
  }
}

TEST(KktLdl, DenseCouplingRowsGoThroughTheFourColumnPanels) {
  // Twelve rows coupled to every primal row (as Ipopt's limited-memory rows are) end the order in
  // one dense supernode of >= 12 columns, which is factored in panels of four columns.
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int nx = 90, m = 30, dense = 12;
  Triplets T = makeKkt(nx, m, rng, 0.0, false, false);
  for (int r = 0; r < dense; ++r) {
    const int row = T.n + r;
    T.add(row, row, -1.0 - u(rng) * u(rng));
    for (int c = 0; c < nx; ++c) T.add(row, c, 0.3 * u(rng));
  }
  T.n += dense;
  for (int round = 0; round < 2; ++round) {
    if (round == 1)  // new values on the same pattern: the cached supernodes again
      for (size_t k = 0; k < T.a.size(); ++k) T.a[k] *= T.irn[k] == T.jcn[k] ? 1.0 + 0.5 * std::abs(u(rng)) : 1.0 + 0.3 * u(rng);
    Factor F = factorize(T);
    ASSERT_EQ(F.info[0], 0) << "round " << round;
    const Eigen::MatrixXd K = T.dense();
    EXPECT_EQ(F.info[14], negativeEigenvalues(K)) << "round " << round;
    EXPECT_EQ(F.info[14], m + dense) << "round " << round;
    const Eigen::VectorXd b = Eigen::VectorXd::Random(T.n);
    const Eigen::VectorXd x = solveWith(F, T.n, b);
    EXPECT_LE((K * x - b).norm(), 1e-10 * (K.norm() * x.norm() + b.norm())) << "round " << round;
  }
}

TEST(KktLdl, ACachedOrderThatMeetsAZeroPivotIsRemadeFromTheSameValues) {
  // The order pairs each multiplier row with a primal neighbour by its values. Zeroing those
  // entries (all duplicates too) on the same pattern makes the kept order meet a zero pivot: the
  // factorization then orders again from values it takes back from its own sums (Ipopt's are
  // overwritten by then) and must solve the new system exactly.
  std::mt19937 rng(31);
  Triplets T = makeKkt(40, 16, rng, 0.0, false, false);
  Factor F = factorize(T);
  ASSERT_EQ(F.info[0], 0);
  const std::vector<int> order_before(F.ikeep.begin(), F.ikeep.begin() + T.n);
  // A multiplier row whose entries towards rows eliminated before it (its partner among them)
  // are zeroed has a zero pivot in the kept order: nothing reaches its diagonal (delta_c = 0).
  std::vector<int> position(static_cast<size_t>(T.n));
  for (int k = 0; k < T.n; ++k) position[order_before[k]] = k;
  int zeroed_rows = 0;
  for (int r = 40; r < T.n && zeroed_rows < 3; ++r) {
    bool before = false, after = false;
    for (size_t k = 0; k < T.a.size(); ++k) {
      const int i = T.irn[k] - 1, j = T.jcn[k] - 1, c = i == r ? j : (j == r ? i : -1);
      if (c < 0 || c == r || T.a[k] == 0.0) continue;
      (position[c] < position[r] ? before : after) = true;
    }
    if (!before || !after) continue;  // keep the row's rank
    for (size_t k = 0; k < T.a.size(); ++k) {
      const int i = T.irn[k] - 1, j = T.jcn[k] - 1, c = i == r ? j : (j == r ? i : -1);
      if (c >= 0 && c != r && position[c] < position[r]) T.a[k] = 0.0;
    }
    ++zeroed_rows;
  }
  ASSERT_GT(zeroed_rows, 0);
  int icntl[30];
  double cntl[5];
  stride_kkt_ldl_init(icntl, cntl);
  int n = T.n, nz = static_cast<int>(T.a.size());
  std::vector<int> iw1(2 * static_cast<size_t>(n));
  std::copy(T.a.begin(), T.a.end(), F.a.begin());
  stride_kkt_ldl_factor(&n, &nz, T.irn.data(), T.jcn.data(), F.a.data(), &F.la, F.iw.data(), &F.liw, F.ikeep.data(),
                        &F.nsteps, &F.maxfrt, iw1.data(), icntl, cntl, F.info);
  ASSERT_EQ(F.info[0], 0);
  EXPECT_NE(std::vector<int>(F.ikeep.begin(), F.ikeep.begin() + n), order_before) << "the order was not remade";
  const Eigen::MatrixXd K = T.dense();
  EXPECT_EQ(F.info[14], negativeEigenvalues(K));
  const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
  const Eigen::VectorXd x = solveWith(F, n, b);
  EXPECT_LE((K * x - b).norm(), 1e-9 * (K.norm() * x.norm() + b.norm()));
}

TEST(KktLdl, InertiaOfAnIndefiniteHessianIsExact) {
  // With an indefinite H the factorization may still succeed (then its inertia is exact, by
  // Sylvester's law) or report a zero pivot; it must never give a wrong count.
  std::mt19937 rng(11);
  int factored = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Triplets T = makeKkt(25, 10, rng, 0.0, true, false);
    Factor F = factorize(T);
    if (F.info[0] != 0) {
      EXPECT_EQ(F.info[0], 3);
      continue;
    }
    ++factored;
    const Eigen::MatrixXd K = T.dense();
    EXPECT_EQ(F.info[14], negativeEigenvalues(K)) << "trial " << trial;
    const Eigen::VectorXd b = Eigen::VectorXd::Random(T.n);
    const Eigen::VectorXd x = solveWith(F, T.n, b);
    EXPECT_LE((K * x - b).norm(), 1e-7 * (K.norm() * x.norm() + b.norm())) << "trial " << trial;
  }
  EXPECT_GT(factored, 10);
}

TEST(KktLdl, RankDeficientJacobianIsReportedSingular) {
  std::mt19937 rng(3);
  const Triplets T = makeKkt(30, 12, rng, 0.0, false, true);
  Factor F = factorize(T);
  EXPECT_EQ(F.info[0], 3) << "a repeated constraint row must give a zero pivot (Ipopt then perturbs delta_c)";
  // With Ipopt's constraint regularization the same system factors.
  const Triplets R = makeKkt(30, 12, rng, 1e-6, false, true);
  Factor G = factorize(R);
  EXPECT_EQ(G.info[0], 0);
  EXPECT_EQ(G.info[14], 12);
}

TEST(KktLdl, AsksForMoreWorkspaceWhenTheArraysAreTooSmall) {
  std::mt19937 rng(5);
  const Triplets T = makeKkt(40, 15, rng, 0.0, false, false);
  Factor F = factorize(T, 0.05);  // far too small at first; factorize() grows it as Ipopt does
  EXPECT_EQ(F.info[0], 0);
  EXPECT_EQ(F.info[14], 15);
}

TEST(KktLdl, ASecondAnalysisOfAPatternReusesTheFirstAndSolvesItsNewValues) {
  // Every Ipopt solve analyses afresh; the process keeps the symbolic analysis per pattern, so a
  // second solve's analysis and first factorization take it over (two hits) and must still give
  // exact solutions and inertia for its own values, even when they are far from the values the
  // order was made from (the pairing weights a^2 / h change by decades).
  std::mt19937 rng(23);
  stride_kkt_ldl_clear_cache();
  const Triplets T = makeKkt(40, 16, rng, 0.0, false, false);
  Factor F = factorize(T);
  ASSERT_EQ(F.info[0], 0);
  EXPECT_EQ(stride_kkt_ldl_cache_hits(), 0);
  std::uniform_real_distribution<double> decades(-3.0, 3.0);
  for (int round = 0; round < 4; ++round) {
    Triplets V = T;
    for (size_t k = 0; k < V.a.size(); ++k) V.a[k] *= (round == 0 ? 1.5 : std::pow(10.0, decades(rng)));
    for (size_t k = 0; k < V.a.size(); ++k)
      if (V.irn[k] == V.jcn[k] && T.a[k] > 0.0) V.a[k] = std::abs(V.a[k]);  // H stays positive
    const int hits_before = stride_kkt_ldl_cache_hits();
    Factor G = factorize(V);
    ASSERT_EQ(G.info[0], 0) << "round " << round;
    EXPECT_EQ(stride_kkt_ldl_cache_hits(), hits_before + 2) << "round " << round;
    const Eigen::MatrixXd K = V.dense();
    EXPECT_EQ(G.info[14], 16);
    EXPECT_EQ(G.info[14], negativeEigenvalues(K));
    const Eigen::VectorXd b = Eigen::VectorXd::Random(V.n);
    const Eigen::VectorXd x = solveWith(G, V.n, b);
    EXPECT_LE((K * x - b).norm(), 1e-9 * (K.norm() * x.norm() + b.norm())) << "round " << round;
  }
  // Another pattern is analysed from scratch; after clearing, this one is too.
  const int hits = stride_kkt_ldl_cache_hits();
  Factor H = factorize(makeKkt(41, 16, rng, 0.0, false, false));
  EXPECT_EQ(H.info[0], 0);
  EXPECT_EQ(stride_kkt_ldl_cache_hits(), hits);
  stride_kkt_ldl_clear_cache();
  Factor J = factorize(T);
  EXPECT_EQ(J.info[0], 0);
  EXPECT_EQ(stride_kkt_ldl_cache_hits(), 0);
}

TEST(KktLdl, IpoptWithItMatchesMumpsOnThePlannerCases) {
  for (const std::string name : {"trot_1.2s_flat", "trot_step_up_box"}) {
    const auto tf = stride::test::loadCase(name);
    stride::planner::PlannerParams params;
    stride::planner::TrajectoryProblem problem(stride::test::robotModel(), params, tf.task);
    const std::vector<double> guess = stride::init::naiveGuess(problem);
    stride::planner::SolverOptions opt;
    opt.max_iterations = tf.max_iterations;
    opt.linear_solver = "ldl";
    const auto ldl = stride::planner::solve(problem, guess, opt);
    opt.linear_solver = "mumps";
    const auto mumps = stride::planner::solve(problem, guess, opt);
    EXPECT_EQ(ldl.stats.linear_solver, "ldl");
    EXPECT_EQ(mumps.stats.linear_solver, "mumps");
    EXPECT_TRUE(ldl.stats.converged) << name << ": " << ldl.stats.status;
    EXPECT_TRUE(mumps.stats.converged) << name << ": " << mumps.stats.status;
    EXPECT_NEAR(ldl.stats.final_cost, mumps.stats.final_cost, 1e-3 * std::abs(mumps.stats.final_cost)) << name;
    // The same iterates up to rounding: the iteration counts stay close.
    EXPECT_LE(std::abs(ldl.stats.iterations - mumps.stats.iterations), 5) << name;
  }
  stride::planner::SolverOptions bad;
  bad.linear_solver = "ma57";
  const auto tf = stride::test::loadCase("trot_1.2s_flat");
  stride::planner::TrajectoryProblem problem(stride::test::robotModel(), stride::planner::PlannerParams{}, tf.task);
  EXPECT_THROW(stride::planner::solve(problem, stride::init::naiveGuess(problem), bad), std::invalid_argument);
}

}  // namespace
