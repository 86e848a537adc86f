// Every constraint and cost derivative against central finite differences, durations included,
// at random points around the naive guess of each benchmark task; and Ipopt's own checker.
#include "planner_test_util.hpp"

#include <stride/planner/euler.hpp>
#include <stride/planner/solver.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <new>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

using namespace stride;
using namespace stride::planner;

namespace {

struct JacCheck {
  double max_rel = 0.0;
  std::string where;
  double outside_pattern = 0.0;  // largest FD derivative at an entry that is not in the pattern
};

// Perturbs the guess randomly but keeps durations inside their bounds.
std::vector<double> randomPoint(const TrajectoryProblem& p, std::mt19937& rng) {
  std::vector<double> x = init::naiveGuess(p), lo(x.size()), hi(x.size());
  p.variableBounds(lo.data(), hi.data());
  std::normal_distribution<double> n(0.0, 1.0);
  for (size_t i = 0; i < x.size(); ++i) {
    const double scale = std::abs(x[i]) > 1e-3 ? 0.05 * std::abs(x[i]) + 0.01 : 0.05;
    x[i] += scale * n(rng);
    if (lo[i] > -1e19) x[i] = std::max(x[i], lo[i] + 1e-3);
    if (hi[i] < 1e19) x[i] = std::min(x[i], hi[i] - 1e-3);
  }
  return x;
}

JacCheck checkJacobian(const TrajectoryProblem& p, const std::vector<double>& x0) {
  const int n = p.numVariables(), m = p.numConstraints();
  const auto& rows = p.jacobianRows();
  const auto& cols = p.jacobianCols();
  std::vector<double> vals(rows.size());
  p.jacobianValues(x0.data(), vals.data());
  std::map<std::pair<int, int>, double> analytic;
  for (size_t k = 0; k < rows.size(); ++k) analytic[{rows[k], cols[k]}] += vals[k];
  JacCheck out;
  std::vector<double> x = x0, gp(m), gm(m);
  for (int j = 0; j < n; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x0[j]));
    x[j] = x0[j] + h;
    p.constraints(x.data(), gp.data());
    x[j] = x0[j] - h;
    p.constraints(x.data(), gm.data());
    x[j] = x0[j];
    for (int i = 0; i < m; ++i) {
      const double fd = (gp[i] - gm[i]) / (2 * h);
      auto it = analytic.find({i, j});
      if (it == analytic.end()) {
        out.outside_pattern = std::max(out.outside_pattern, std::abs(fd));
        continue;
      }
      const double rel = std::abs(it->second - fd) / std::max(1.0, std::abs(fd));
      if (rel > out.max_rel) {
        out.max_rel = rel;
        std::ostringstream s;
        std::string group;
        for (const auto& g : p.rowGroups())
          if (i >= g.begin && i < g.begin + g.count) group = g.name;
        s << group << " row " << i << " d/d " << p.layout()->variableName(j) << ": analytic " << it->second
          << " fd " << fd;
        out.where = s.str();
      }
    }
  }
  return out;
}

// Every cost term switched on (some are off by default).
PlannerParams allCosts() {
  PlannerParams p;
  p.w_base_height = 0.5;
  p.w_base_attitude = 0.3;
  p.w_foothold_nominal = 0.7;
  return p;
}

}  // namespace

TEST(PlannerJacobian, ConstraintsMatchFiniteDifferencesOnEveryCase) {
  std::mt19937 rng(7);
  for (const auto& name : test::caseNames()) {
    const auto tf = test::loadCase(name);
    TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
    for (int trial = 0; trial < 3; ++trial) {
      const auto x = randomPoint(p, rng);
      const JacCheck c = checkJacobian(p, x);
      EXPECT_LE(c.max_rel, 1e-6) << name << ": " << c.where;
      EXPECT_LE(c.outside_pattern, 1e-7) << name << ": a derivative outside the sparsity pattern";
    }
  }
}

TEST(PlannerJacobian, ConstraintsMatchFiniteDifferencesBetweenNodes) {
  // Dynamics and range of motion sampled off the base nodes (mid-polynomial), the rows whose
  // base part is a true Hermite interpolation.
  PlannerParams params;
  params.dt_dynamics = 0.05;
  params.dt_range_of_motion = 0.03;
  std::mt19937 rng(17);
  for (const char* name : {"trot_1.2s_flat", "trot_midswing_flat"}) {
    const auto tf = test::loadCase(name);
    TrajectoryProblem p(test::robotModel(), params, tf.task);
    const JacCheck c = checkJacobian(p, randomPoint(p, rng));
    EXPECT_LE(c.max_rel, 1e-6) << name << ": " << c.where;
    EXPECT_LE(c.outside_pattern, 1e-7) << name;
  }
}

TEST(PlannerJacobian, PinnedFinalStateRowsMatchFiniteDifferencesAndTheNaiveGuessMeetsThem) {
  // Goal::pin_final_state: 12 goal rows (pose, height, roll, pitch, velocity, Euler rates).
  std::mt19937 rng(23);
  auto tf = test::loadCase("trot_1.2s_flat");
  Task task = tf.task;
  task.goal.stop = false;
  task.goal.pin_final_state = true;
  task.goal.z = task.start.position.z() + 0.01;
  task.goal.roll = 0.02;
  task.goal.pitch = -0.03;
  task.goal.linear_velocity = Vec3(0.3, -0.05, 0.02);
  task.goal.euler_rate = Vec3(0.1, -0.2, 0.05);
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, task);
  const auto goal = std::find_if(p.rowGroups().begin(), p.rowGroups().end(), [](const RowGroup& g) { return g.name == "goal"; });
  ASSERT_NE(goal, p.rowGroups().end());
  EXPECT_EQ(goal->count, 12);
  const JacCheck c = checkJacobian(p, randomPoint(p, rng));
  EXPECT_LE(c.max_rel, 1e-6) << c.where;
  EXPECT_LE(c.outside_pattern, 1e-7);
  // The naive guess's line ends in the pinned state: every goal row is met.
  const std::vector<double> x = init::naiveGuess(p);
  std::vector<double> g(static_cast<std::size_t>(p.numConstraints()));
  p.constraints(x.data(), g.data());
  for (int r = goal->begin; r < goal->begin + goal->count; ++r) EXPECT_NEAR(g[static_cast<std::size_t>(r)], 0.0, 1e-12) << "goal row " << r - goal->begin;
  const int last = p.layout()->num_base_nodes - 1;
  EXPECT_DOUBLE_EQ(x[static_cast<std::size_t>(p.layout()->baseVar(last, base_var::kVel))], 0.3);
  EXPECT_DOUBLE_EQ(x[static_cast<std::size_t>(p.layout()->baseVar(last, base_var::kEulerRate + 1))], -0.2);
  // Contradictory or non-finite final states are refused by name.
  Task bad = task;
  bad.goal.stop = true;
  try {
    TrajectoryProblem q(test::robotModel(), PlannerParams{}, bad);
    ADD_FAILURE() << "stop with pin_final_state was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pin_final_state"), std::string::npos) << e.what();
  }
  bad = task;
  bad.goal.linear_velocity.y() = std::nan("");
  EXPECT_THROW(TrajectoryProblem(test::robotModel(), PlannerParams{}, bad), std::invalid_argument);
  bad = task;
  bad.goal.z = -1.0;
  EXPECT_THROW(TrajectoryProblem(test::robotModel(), PlannerParams{}, bad), std::invalid_argument);
}

TEST(PlannerJacobian, CostGradientMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  for (const auto& name : test::caseNames()) {
    const auto tf = test::loadCase(name);
    TrajectoryProblem p(test::robotModel(), allCosts(), tf.task);
    const auto x0 = randomPoint(p, rng);
    std::vector<double> grad(x0.size()), x = x0;
    p.costGradient(x0.data(), grad.data());
    double worst = 0.0;
    for (size_t j = 0; j < x0.size(); ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x0[j]));
      x[j] = x0[j] + h;
      const double fp = p.cost(x.data());
      x[j] = x0[j] - h;
      const double fm = p.cost(x.data());
      x[j] = x0[j];
      const double fd = (fp - fm) / (2 * h);
      worst = std::max(worst, std::abs(fd - grad[j]) / std::max(1.0, std::abs(fd)));
    }
    EXPECT_LE(worst, 1e-6) << name;
  }
}

TEST(PlannerJacobian, PatternIsFixedAndWithoutDuplicates) {
  const auto tf = test::loadCase("trot_midswing_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  std::map<std::pair<int, int>, int> seen;
  for (size_t k = 0; k < p.jacobianRows().size(); ++k) ++seen[{p.jacobianRows()[k], p.jacobianCols()[k]}];
  for (const auto& [rc, count] : seen) ASSERT_EQ(count, 1) << "duplicate entry " << rc.first << "," << rc.second;
  // Every row has at least one entry.
  std::vector<int> per_row(p.numConstraints(), 0);
  for (int r : p.jacobianRows()) ++per_row[r];
  for (int r = 0; r < p.numConstraints(); ++r) EXPECT_GT(per_row[r], 0) << "row " << r;
}

TEST(PlannerJacobian, IpoptDerivativeCheckerFindsNoError) {
  const char* case_name = std::getenv("STRIDE_DERIV_CASE") ? std::getenv("STRIDE_DERIV_CASE") : "trot_1.2s_flat";
  const auto tf = test::loadCase(case_name);
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  // At the naive guess (a realistic point): forward differences on far-off random points are
  // swamped by the superquadric's |u|^4 growth.
  // Durations moved off the 0.1 s constraint grid: at a sample exactly on a phase switch the
  // derivative is one-sided and a forward difference sees the kink.
  auto x = init::naiveGuess(p);
  for (int i = 0; i < kNumFeet; ++i) {
    x[p.layout()->footVar(i, foot_var::kStance1Duration)] += 0.013;
    x[p.layout()->footVar(i, foot_var::kSwingDuration)] += 0.007;
  }
  const std::string log = std::string(STRIDE_BINARY_DIR) + "/ipopt_derivative_check.txt";
  std::remove(log.c_str());
  SolverOptions o;
  o.max_iterations = 0;
  o.ipopt_options = {{"derivative_test", "first-order"},
                     {"derivative_test_tol", "1e-4"},
                     {"point_perturbation_radius", "0.0"},  // check at our point, not a random one
                     {"output_file", log},
                     {"file_print_level", "5"}};
  const SolveResult r = solve(p, x, o);
  std::ifstream in(log);
  ASSERT_TRUE(in.good()) << "no Ipopt output at " << log;
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_NE(ss.str().find("No errors detected by derivative checker"), std::string::npos)
      << ss.str().substr(0, 4000);
}

namespace {
// Gradient of the Lagrangian sigma f + lambda^T g from the analytic first derivatives.
std::vector<double> lagrangianGradient(const TrajectoryProblem& p, const std::vector<double>& x, double sigma,
                                       const std::vector<double>& lambda) {
  std::vector<double> grad(x.size()), vals(p.jacobianNonZeros());
  p.costGradient(x.data(), grad.data());
  for (auto& v : grad) v *= sigma;
  p.jacobianValues(x.data(), vals.data());
  for (size_t k = 0; k < vals.size(); ++k) grad[p.jacobianCols()[k]] += lambda[p.jacobianRows()[k]] * vals[k];
  return grad;
}

// The curvature of rows [begin, begin + count) alone (random multipliers there, zero elsewhere,
// no cost) against central differences of the analytic Lagrangian gradient: the worst relative
// error inside the Hessian's pattern, the largest difference outside it, and the largest entry.
struct RowHessianCheck {
  double worst = 0.0, outside = 0.0, largest = 0.0;
};
RowHessianCheck checkRowHessian(const TrajectoryProblem& p, const std::vector<double>& x0, int begin, int count,
                                std::mt19937& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<double> lambda(p.numConstraints(), 0.0);
  for (int r = begin; r < begin + count; ++r) lambda[r] = n01(rng);
  std::vector<double> vals(p.hessianNonZeros());
  p.hessianValues(x0.data(), 0.0, lambda.data(), vals.data());
  std::map<std::pair<int, int>, double> H;
  for (size_t k = 0; k < vals.size(); ++k) H[{p.hessianRows()[k], p.hessianCols()[k]}] += vals[k];
  RowHessianCheck c;
  auto x = x0;
  for (size_t j = 0; j < x0.size(); ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x0[j]));
    x[j] = x0[j] + h;
    const auto gp = lagrangianGradient(p, x, 0.0, lambda);
    x[j] = x0[j] - h;
    const auto gm = lagrangianGradient(p, x, 0.0, lambda);
    x[j] = x0[j];
    for (size_t i = j; i < x0.size(); ++i) {
      const double fd = (gp[i] - gm[i]) / (2 * h);
      c.largest = std::max(c.largest, std::abs(fd));
      auto it = H.find({static_cast<int>(i), static_cast<int>(j)});
      if (it == H.end()) {
        c.outside = std::max(c.outside, std::abs(fd));
        continue;
      }
      c.worst = std::max(c.worst, std::abs(it->second - fd) / std::max(1.0, std::abs(fd)));
    }
  }
  return c;
}
}  // namespace

TEST(PlannerHessian, MatchesFiniteDifferencesOfTheLagrangianGradient) {
  std::mt19937 rng(21);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (const auto& name : test::caseNames()) {
    const auto tf = test::loadCase(name);
    TrajectoryProblem p(test::robotModel(), allCosts(), tf.task);
    const auto x0 = randomPoint(p, rng);
    std::vector<double> lambda(p.numConstraints());
    for (auto& l : lambda) l = n01(rng);
    const double sigma = 0.7;
    std::vector<double> vals(p.hessianNonZeros());
    p.hessianValues(x0.data(), sigma, lambda.data(), vals.data());
    std::map<std::pair<int, int>, double> H;
    for (size_t k = 0; k < vals.size(); ++k) {
      const int r = p.hessianRows()[k], c = p.hessianCols()[k];
      ASSERT_GE(r, c) << "upper-triangle entry";
      H[{r, c}] += vals[k];
    }
    const bool planar = name.find("box") == std::string::npos;
    double worst = 0.0, outside = 0.0;
    std::string where;
    auto x = x0;
    for (size_t j = 0; j < x0.size(); ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x0[j]));
      x[j] = x0[j] + h;
      const auto gp = lagrangianGradient(p, x, sigma, lambda);
      x[j] = x0[j] - h;
      const auto gm = lagrangianGradient(p, x, sigma, lambda);
      x[j] = x0[j];
      for (size_t i = j; i < x0.size(); ++i) {
        const double fd = (gp[i] - gm[i]) / (2 * h);
        auto it = H.find({static_cast<int>(i), static_cast<int>(j)});
        if (it == H.end()) {
          outside = std::max(outside, std::abs(fd));
          continue;
        }
        const double rel = std::abs(it->second - fd) / std::max(1.0, std::abs(fd));
        if (rel > worst) {
          worst = rel;
          where = p.layout()->variableName(static_cast<int>(i)) + " x " + p.layout()->variableName(static_cast<int>(j)) +
                  ": analytic " + std::to_string(it->second) + " fd " + std::to_string(fd);
        }
      }
    }
    // On planar terrain the Hessian is exact; on the box the friction rows' normal curvature is
    // left out (documented), so only a looser bound holds there.
    EXPECT_LE(worst, planar ? 1e-5 : 1e-2) << name << ": " << where;
    EXPECT_LE(outside, planar ? 1e-5 : 1e-2) << name << ": curvature outside the Hessian pattern";
  }
}

// The swing path rows (core/planner/src/swing_path.hpp) where their terrain terms are not flat:
// the step-up box with edges ramping over 0.3 m, so every sample of the front swings sees
// gradient and curvature. Flat ground gets no such rows.
TEST(PlannerSwingPath, RowsMatchFiniteDifferencesOnARampAndAreAbsentOnFlatGround) {
  auto flat = test::loadCase("trot_1.2s_flat");
  const TrajectoryProblem pf(test::robotModel(), PlannerParams{}, flat.task);
  int flat_rows = -1;
  for (const auto& g : pf.rowGroups()) {
    if (g.name == "swing_path") flat_rows = g.count;
  }
  EXPECT_EQ(flat_rows, 0) << "flat ground needs no swing path rows";

  // Up: the front feet swing onto the box, their shanks trailing over lower ground. Down: the
  // robot stands on a 0.20 m platform whose edge (ramped over 0.1 m) lies ahead, the front
  // feet step down and their shanks trail over the edge.
  for (const bool down : {false, true}) {
  auto tf = test::loadCase("trot_step_up_box");
  terrain::Box box;
  box.center = down ? Eigen::Vector3d(-0.5, 0.0, -0.10) : Eigen::Vector3d(1.3, 0.0, 0.05);
  box.size = down ? Eigen::Vector3d(2.2, 2.0, 0.20) : Eigen::Vector3d(1.4, 2.0, 0.10);
  tf.task.terrain = std::make_shared<terrain::BoxTerrain>(down ? -0.20 : 0.0, std::vector<terrain::Box>{box}, down ? 0.1 : 0.3);
  PlannerParams params = allCosts();
  params.shank_rows = true;
  const TrajectoryProblem p(test::robotModel(), params, tf.task);
  const RowGroup* rows = nullptr;
  for (const auto& g : p.rowGroups())
    if (g.name == "swing_path") rows = &g;
  ASSERT_NE(rows, nullptr);
  EXPECT_EQ(rows->count, 2 * (11 + 10)) << "the two front feet swing over the edge (path and shank rows), the hind feet stay on flat ground";
  std::mt19937 rng(5);
  for (int trial = 0; trial < 3; ++trial) {
    const auto x0 = randomPoint(p, rng);
    const JacCheck c = checkJacobian(p, x0);
    EXPECT_LE(c.max_rel, 1e-6) << c.where;
    EXPECT_LE(c.outside_pattern, 1e-7);
    // Curvature of the swing path rows alone (multipliers on the other rows zero): exact.
    const auto [worst, outside, largest] = checkRowHessian(p, x0, rows->begin, rows->count, rng);
    EXPECT_GT(largest, 1e-2) << "the ramp gives the rows curvature";
    EXPECT_LE(worst, 1e-5) << (down ? "down" : "up");
    EXPECT_LE(outside, 1e-6) << (down ? "down" : "up");
  }
  }
}

// The leg-reach rows (PlannerParams::leg_reach: hip-to-foot distance against the leg's length),
// one per range-of-motion sample: Jacobian and their curvature alone against finite differences,
// and their value at the nominal stance against the hip-to-foot distance computed here.
TEST(PlannerLegReach, RowsMatchFiniteDifferencesAndTheHipToFootDistance) {
  int value_checks = 0;
  for (const char* name : {"trot_1.2s_flat", "trot_midswing_flat"}) {
    const auto tf = test::loadCase(name);
    PlannerParams params = allCosts();
    params.dt_range_of_motion = 0.03;  // samples between base nodes too
    const TrajectoryProblem off(test::robotModel(), params, tf.task);
    params.leg_reach = 0.9;
    const TrajectoryProblem p(test::robotModel(), params, tf.task);
    const RowGroup *rows = nullptr, *rom = nullptr;
    for (const auto& g : p.rowGroups()) {
      if (g.name == "leg_reach") rows = &g;
      if (g.name == "range_of_motion") rom = &g;
    }
    ASSERT_NE(rows, nullptr);
    ASSERT_NE(rom, nullptr);
    EXPECT_EQ(rows->count, rom->count) << "one leg-reach row per range-of-motion sample";
    EXPECT_EQ(p.numConstraints(), off.numConstraints() + rows->count);
    for (const auto& g : off.rowGroups()) EXPECT_NE(g.name, "leg_reach") << "off by default";

    // At the naive guess, LF's first sample (t = 0: the task's start pose and, standing, its
    // foot): (|R^T (foot - CoM) - hip| / (0.9 L))^2.
    if (tf.task.feet[0].phase == FootPhase::kStance) {
      const auto xg = init::naiveGuess(p);
      std::vector<double> g(p.numConstraints());
      p.constraints(xg.data(), g.data());
      const PlannerModel& m = test::robotModel();
      const Vec3 u = euler::rotation<double>(tf.task.start.euler).transpose() * (tf.task.feet[0].position - tf.task.start.position) - m.hip[0];
      const double d0 = u.norm() / (0.9 * m.leg_length[0]);
      EXPECT_GT(m.leg_length[0], 0.5);
      EXPECT_GT(d0, 0.5);
      EXPECT_NEAR(g[static_cast<size_t>(rows->begin)], d0 * d0, 1e-9) << name;
      ++value_checks;
    }

    std::mt19937 rng(29);
    for (int trial = 0; trial < 2; ++trial) {
      const auto x0 = randomPoint(p, rng);
      const JacCheck c = checkJacobian(p, x0);
      EXPECT_LE(c.max_rel, 1e-6) << name << ": " << c.where;
      EXPECT_LE(c.outside_pattern, 1e-7) << name;
      const auto [worst, outside, largest] = checkRowHessian(p, x0, rows->begin, rows->count, rng);
      EXPECT_GT(largest, 1e-2) << name << ": the rows have curvature";
      EXPECT_LE(worst, 1e-5) << name;
      EXPECT_LE(outside, 1e-6) << name;
    }
  }
  EXPECT_GE(value_checks, 1);
}

// Parameters by name (stride_plan --param, stride_onboard --planner-param).
TEST(PlannerParams, SetByNameTakesKnownNamesAndRejectsBadInput) {
  PlannerParams p;
  setParam(p, "duration_window", 0.08);
  EXPECT_EQ(p.duration_window, 0.08);
  EXPECT_FALSE(p.shank_rows);
  EXPECT_EQ(p.leg_reach, 0.0);
  setParam(p, "leg_reach", 0.95);
  EXPECT_EQ(p.leg_reach, 0.95);
  setParam(p, "shank_rows", 1.0);
  EXPECT_TRUE(p.shank_rows);
  setParam(p, "shank_rows", 0.0);
  EXPECT_FALSE(p.shank_rows);
  EXPECT_THROW(setParam(p, "shank_rows", 0.5), std::invalid_argument);
  EXPECT_THROW(setParam(p, "no_such_parameter", 1.0), std::invalid_argument);
  EXPECT_THROW(setParam(p, "duration_window", std::nan("")), std::invalid_argument);
  EXPECT_EQ(p.duration_window, 0.08) << "a rejected value leaves the parameter as it was";
  EXPECT_EQ(p.foothold_keep_out, 0.0) << "off by default";
  setParam(p, "foothold_keep_out", 0.05);
  setParam(p, "foothold_keep_out_riser", 0.92);
  EXPECT_EQ(p.foothold_keep_out, 0.05);
  EXPECT_EQ(p.foothold_keep_out_riser, 0.92);
  EXPECT_EQ(p.foothold_keep_out_cross, 0.0) << "off by default";
  setParam(p, "foothold_keep_out_cross", 0.03);
  EXPECT_EQ(p.foothold_keep_out_cross, 0.03);
  EXPECT_NO_THROW(p.validate());
  setParam(p, "foothold_keep_out_cross", -0.01);
  EXPECT_THROW(p.validate(), std::invalid_argument);
  setParam(p, "foothold_keep_out_cross", 0.03);
  setParam(p, "foothold_keep_out", 0.5);  // set by name, refused where the problem is built
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

// Allocation counter for the evaluation-without-allocation check below (global new/delete
// replaced by malloc/free, which GCC's mismatch warning cannot see through).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
bool g_counting = false;
}  // namespace
// glibc: interpose malloc too, so Eigen's aligned_malloc (which bypasses operator new) is seen.
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* malloc(std::size_t n) {
  if (g_counting) ++g_allocations;
  return __libc_malloc(n);
}
void* operator new(std::size_t n) {
  if (void* p = std::malloc(n ? n : 1)) return p;  // counted in malloc
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

TEST(PlannerEvaluation, DoesNotAllocate) {
  const auto tf = test::loadCase("trot_step_up_box");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const auto x = init::naiveGuess(p);
  std::vector<double> g(p.numConstraints()), grad(x.size()), jac(p.jacobianNonZeros()), hess(p.hessianNonZeros()),
      lambda(p.numConstraints(), 0.3);
  p.jacobianValues(x.data(), jac.data());  // warm
  g_allocations = 0;
  g_counting = true;
  const double c = p.cost(x.data());
  p.costGradient(x.data(), grad.data());
  p.constraints(x.data(), g.data());
  p.jacobianValues(x.data(), jac.data());
  p.hessianValues(x.data(), 1.0, lambda.data(), hess.data());
  g_counting = false;
  EXPECT_TRUE(std::isfinite(c));
  EXPECT_EQ(g_allocations.load(), 0);
  // The counter does see allocations.
  g_counting = true;
  std::vector<double> probe(1000);
  g_counting = false;
  EXPECT_GT(g_allocations.load(), 0);
  EXPECT_EQ(probe.size(), 1000u);
}
