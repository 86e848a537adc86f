// Solutions of the benchmark tasks are physical when sampled 10x finer than the constraint grid;
// bad tasks give clear errors or a failure status; the solver API (initial-state provider, warm
// start, wall-time limit, sampling inside a fixed swing) does what its header says.
#include "planner_test_util.hpp"

#include <stride/planner/solver.hpp>

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <regex>
#include <string>

using namespace stride;
using namespace stride::planner;

namespace Ipopt {
double CpuTime();  // defined by the planner library over libipopt's (ipopt_solver.cpp)
}

namespace {
SolveResult solveCase(const std::string& name, const SolverOptions* o = nullptr) {
  const auto tf = test::loadCase(name);
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  SolverOptions opt = o ? *o : coldStartOptions();  // as stride_bench planner
  opt.max_iterations = tf.max_iterations;
  return solve(p, init::naiveGuess(p), opt);
}

void expectThrowsWith(const std::function<void()>& f, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one mentioning '" << text << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}
}  // namespace

class SolveCase : public ::testing::TestWithParam<std::string> {};

TEST_P(SolveCase, ConvergesToAPhysicalPlan) {
  const SolveResult r = solveCase(GetParam());
  ASSERT_TRUE(r.stats.converged) << r.stats.status << " inf_pr " << r.stats.final_inf_pr << " in "
                                 << r.stats.worst_group;
  EXPECT_LE(r.stats.final_inf_pr, 1e-4);
  // Iteration 0 included; restoration-phase iterations are recorded too.
  EXPECT_GE(static_cast<int>(r.stats.per_iteration.size()), r.stats.iterations + 1);
  const PlannerParams params;
  const PhysicsReport ph = checkPhysics(r.solution, params.dt_dynamics / 10.0);
  const double mg = test::robotModel().mass * test::robotModel().gravity;
  RecordProperty("rms_linear_residual_n", std::to_string(ph.rms_linear_residual));
  RecordProperty("max_linear_residual_n", std::to_string(ph.max_linear_residual));
  std::cout << GetParam() << ": residual lin rms " << ph.rms_linear_residual << " max " << ph.max_linear_residual
            << " N, ang rms " << ph.rms_angular_residual << " max " << ph.max_angular_residual
            << " N m, friction " << ph.max_friction_violation << " N, slip " << ph.max_stance_slip
            << " m, stance height " << ph.max_stance_height_error << " m, swing force " << ph.max_swing_force
            << " N, range of motion " << ph.max_range_of_motion << "\n";
  // Between the 0.1 s dynamics samples the cubic forces and the linear base acceleration differ:
  // a few percent of the weight on average. The 1.0 s trot's swings shrink to the 0.2 s minimum
  // and its residual doubles (measured 44 N rms, 186 N max): looser bounds there, stated.
  const bool short_trot = GetParam() == "trot_1.0s_flat";
  EXPECT_LE(ph.rms_linear_residual, (short_trot ? 0.1 : 0.08) * mg);
  EXPECT_LE(ph.max_linear_residual, (short_trot ? 0.4 : 0.25) * mg);
  EXPECT_LE(ph.rms_angular_residual, 0.04 * mg);
  EXPECT_LE(ph.max_friction_violation, 0.01 * mg);
  EXPECT_LE(ph.max_stance_slip, 1e-9);           // one foothold variable per stance
  EXPECT_LE(ph.max_stance_height_error, 1e-4);   // on the terrain
  EXPECT_EQ(ph.max_swing_force, 0.0);            // no force out of contact
  // Clearance is sampled at the apex and two mid-swing points: a foot landing 9 cm past the
  // 0.2 m step's edge dips 2.1 cm into the edge between them (measured).
  EXPECT_LE(ph.max_swing_penetration, GetParam() == "trot_2.4s_step_0.2m" ? 0.03 : 0.02);
  EXPECT_LE(ph.max_range_of_motion, 1.15);
  // Durations were optimized: at least one foot's timing moved off the nominal gait.
  int moved = 0;
  for (int i = 0; i < kNumFeet; ++i) {
    const auto s = r.solution.schedule(i);
    const auto& f = r.solution.layout().feet[i];
    if (std::abs(s.lift_off - s.window_start - f.nominal_stance1) > 1e-3) ++moved;
  }
  EXPECT_GT(moved, 0);
}

INSTANTIATE_TEST_SUITE_P(Benchmarks, SolveCase, ::testing::ValuesIn(test::caseNames()));

TEST(SolveApi, FixedSwingIsSampledFromTheTaskAndCarriesNoForce) {
  const auto tf = test::loadCase("trot_midswing_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const Solution guess(p.layout(), init::naiveGuess(p));
  const PlanSample s0 = guess.sample(0.0);
  EXPECT_FALSE(s0.contact[0]);
  EXPECT_LE((s0.foot_position[0] - tf.task.feet[0].position).norm(), 1e-12);
  EXPECT_EQ(s0.foot_force[0].norm(), 0.0);
  EXPECT_TRUE(s0.contact[1]);
  const FootSchedule sch = guess.schedule(0);
  EXPECT_TRUE(sch.starts_in_swing);
  EXPECT_NEAR(sch.window_start, 0.15, 1e-12);
  EXPECT_TRUE(guess.sample(0.16).contact[0]);
}

TEST(SolveApi, InitialStateTargetRefreshedDuringTheSolveIsMet) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  struct Shift : InitialStateProvider {
    int calls = 0;
    bool update(int iteration, InitialStateTarget* t) override {
      ++calls;
      if (iteration != 3) return false;
      t->base.position.x() += 0.01;  // the state estimate moved by 1 cm
      t->base.linear_velocity.x() = 0.05;
      return true;
    }
  } provider;
  SolverOptions o;
  const SolveResult r = solve(p, init::naiveGuess(p), o, &provider);
  EXPECT_GT(provider.calls, 3);
  ASSERT_TRUE(r.stats.converged) << r.stats.status;
  const PlanSample s = r.solution.sample(0.0);
  EXPECT_NEAR(s.base_position.x(), tf.task.start.position.x() + 0.01, 1e-4);
  EXPECT_NEAR(s.base_linear_velocity.x(), 0.05, 1e-4);
}

// An Ipopt option Ipopt refuses is an error naming it, not a solve that quietly runs on the default
// (gamma_phi=1 used to be dropped: the bench's counts came out identical to the default's).
TEST(SolveApi, IpoptOptionsIpoptRefusesAreErrors) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const std::vector<double> guess = init::naiveGuess(p);
  const std::vector<std::pair<std::string, std::string>> refused = {
      {"gamma_phi", "1"},         // numeric, out of (0, 1)
      {"gamma_phi", "small"},     // not a number
      {"max_iter", "2.5"},        // not an integer
      {"mu_strategy", "fastest"}, // not among its choices
      {"no_such_option", "1"}};
  for (const auto& [name, value] : refused) {
    SolverOptions o;
    o.max_iterations = 2;
    o.ipopt_options = {{name, value}};
    try {
      (void)solve(p, guess, o);
      ADD_FAILURE() << name << "=" << value << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  // Accepted: an integer written for a numeric option, an integer, a string choice.
  SolverOptions o;
  o.max_iterations = 2;
  o.ipopt_options = {{"gamma_phi", "0.01"}, {"obj_scaling_factor", "2"}, {"max_soc", "2"}, {"mu_strategy", "monotone"}};
  EXPECT_NO_THROW((void)solve(p, guess, o));
}

TEST(SolveApi, WarmStartFromASolutionConvergesInFewIterations) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const SolveResult cold = solve(p, init::naiveGuess(p), SolverOptions{});
  ASSERT_TRUE(cold.stats.converged);
  SolverOptions o;
  o.warm_start = true;
  const SolveResult warm = solve(p, cold.point.x, o, nullptr, &cold.point);
  EXPECT_TRUE(warm.stats.converged) << warm.stats.status;
  EXPECT_LT(warm.stats.iterations, cold.stats.iterations);
  EXPECT_LE(warm.stats.iterations, 10);
}

TEST(SolveApi, WarmStartFromAPrimalGuessAloneWorks) {
  const auto tf = test::loadCase("trot_midswing_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const SolveResult cold = solve(p, init::naiveGuess(p), SolverOptions{});
  ASSERT_TRUE(cold.stats.converged);
  InitialStateTarget t = p.initialStateTarget();
  t.base.position.x() += 0.02;  // the next cycle's state differs a little
  p.setInitialStateTarget(t);
  SolverOptions o;
  o.warm_start = true;
  const SolveResult warm = solve(p, cold.point.x, o);  // no duals
  EXPECT_TRUE(warm.stats.converged) << warm.stats.status;
  EXPECT_NEAR(warm.solution.sample(0.0).base_position.x(), t.base.position.x(), 1e-4);
}

TEST(SolveApi, WallTimeLimitStopsWithAFailureStatus) {
  SolverOptions o;
  o.max_wall_time_s = 1e-4;
  const SolveResult r = solveCase("walk_3.0s_flat", &o);
  EXPECT_FALSE(r.stats.converged);
  EXPECT_NE(r.stats.status.find("user_requested_stop"), std::string::npos) << r.stats.status;
}

// libipopt's calls of Ipopt::CpuTime go through its PLT to the first definition in the global
// lookup scope, which RTLD_DEFAULT searches in the same order: it must be the planner's (this
// executable's), not libipopt's getrusage-based one.
TEST(SolveApi, IpoptTaskTimersBindToThePlannersClock) {
  void* bound = dlsym(RTLD_DEFAULT, "_ZN5Ipopt7CpuTimeEv");
  ASSERT_NE(bound, nullptr);
  EXPECT_EQ(bound, reinterpret_cast<void*>(&Ipopt::CpuTime));
  Dl_info info{};
  ASSERT_NE(dladdr(bound, &info), 0);
  EXPECT_EQ(std::string(info.dli_fname).find("libipopt"), std::string::npos) << info.dli_fname;
  const double t0 = Ipopt::CpuTime();
  const SolveResult r = solveCase("trot_1.2s_flat");
  EXPECT_TRUE(r.stats.converged) << r.stats.status;
  EXPECT_GE(Ipopt::CpuTime() - t0, 1e-3 * r.stats.solve_ms);
}

TEST(SolveApi, IterationCapGivesAnHonestStatus) {
  SolverOptions o;
  o.max_iterations = 2;
  const auto tf = test::loadCase("trot_step_up_box");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const SolveResult r = solve(p, init::naiveGuess(p), o);
  EXPECT_FALSE(r.stats.converged);
  EXPECT_EQ(r.stats.status, "maximum_iterations_exceeded");
  EXPECT_GT(r.stats.final_inf_pr, 1e-4);  // reported, not hidden
}

TEST(SolveApi, CappedSolveReturnsItsLeastViolatingIterate) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const std::vector<double> guess = init::naiveGuess(p);
  int improved = 0;
  for (int cap : {4, 6, 8, 10, 12}) {
    SolverOptions o;
    o.max_iterations = cap;
    o.return_best_iterate = false;
    const SolveResult last = solve(p, guess, o);
    o.return_best_iterate = true;
    const SolveResult best = solve(p, guess, o);
    EXPECT_EQ(best.stats.status, last.stats.status);  // Ipopt's status is kept
    EXPECT_FALSE(best.stats.converged);
    EXPECT_LE(best.stats.final_inf_pr, last.stats.final_inf_pr) << "cap " << cap;
    EXPECT_NEAR(best.stats.final_inf_pr, p.maxViolation(best.point.x.data()), 1e-12);
    EXPECT_LE(best.stats.returned_iteration, best.stats.iterations);
    if (best.stats.returned_iteration < best.stats.iterations) {
      ++improved;
      EXPECT_LT(best.stats.final_inf_pr, last.stats.final_inf_pr);
      EXPECT_TRUE(best.point.lambda.empty()) << "an earlier iterate's multipliers are not claimed";
    }
  }
  EXPECT_GT(improved, 0) << "the capped trot has non-monotone violations: some cap must stop after a better iterate";
  RecordProperty("caps_with_an_earlier_best_iterate", improved);
  // A converged solve returns its last point.
  SolverOptions o;
  o.max_iterations = tf.max_iterations;
  const SolveResult r = solve(p, guess, o);
  ASSERT_TRUE(r.stats.converged);
  EXPECT_EQ(r.stats.returned_iteration, r.stats.iterations);
}

// force_variable_scale changes only the units Ipopt works in: the same problem is solved (cost
// and violation), and the iterates it reports and returns are in our units (forces in N).
TEST(SolveApi, ForceVariableScalingSolvesTheSameProblemInOurUnits) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const std::vector<double> guess = init::naiveGuess(p);
  SolverOptions o;
  o.max_iterations = tf.max_iterations;
  o.exact_hessian = true;
  const SolveResult plain = solve(p, guess, o);
  o.force_variable_scale = 0.05;
  const SolveResult scaled = solve(p, guess, o);
  ASSERT_TRUE(plain.stats.converged) << plain.stats.status;
  ASSERT_TRUE(scaled.stats.converged) << scaled.stats.status;
  EXPECT_LE(scaled.stats.final_inf_pr, 1e-4);
  EXPECT_NEAR(scaled.stats.final_cost, plain.stats.final_cost, 0.02 * plain.stats.final_cost);
  EXPECT_NEAR(scaled.stats.final_cost, p.cost(scaled.point.x.data()), 1e-9);
  // The same rows: inf_pr at iteration 0 is the guess's, whatever the variables' scaling.
  ASSERT_FALSE(scaled.stats.per_iteration.empty());
  EXPECT_NEAR(scaled.stats.per_iteration[0].inf_pr, plain.stats.per_iteration[0].inf_pr,
              1e-9 * plain.stats.per_iteration[0].inf_pr);
  const auto max_force = [&](const std::vector<double>& x) {
    double m = 0.0;
    for (const FootLayout& f : p.layout()->feet)
      for (int j = f.offset + foot_var::kForces; j < f.offset + f.size; ++j) m = std::max(m, std::abs(x[static_cast<size_t>(j)]));
    return m;
  };
  const double f_plain = max_force(plain.point.x);
  EXPECT_NEAR(max_force(scaled.point.x), f_plain, 0.2 * f_plain);
  // Capped solves that return an earlier iterate return it unscaled too (limited-memory Hessian,
  // as in CappedSolveReturnsItsLeastViolatingIterate: some caps stop after a better iterate).
  int earlier = 0;
  SolverOptions capped;
  capped.force_variable_scale = 0.05;
  for (int cap : {4, 6, 8, 10, 12}) {
    capped.max_iterations = cap;
    const SolveResult r = solve(p, guess, capped);
    EXPECT_NEAR(r.stats.final_inf_pr, p.maxViolation(r.point.x.data()), 1e-12);
    if (r.stats.returned_iteration < r.stats.iterations) {
      ++earlier;
      EXPECT_GT(max_force(r.point.x), 0.3 * f_plain) << "cap " << cap << ": forces of a scaled iterate";
    }
  }
  EXPECT_GT(earlier, 0) << "no capped solve returned an earlier iterate: the unscaling is not exercised";
  RecordProperty("caps_with_an_earlier_best_iterate", earlier);
  capped.force_variable_scale = -1.0;
  expectThrowsWith([&] { solve(p, guess, capped); }, "force_variable_scale");
  capped.force_variable_scale = std::nan("");
  expectThrowsWith([&] { solve(p, guess, capped); }, "force_variable_scale");
}

// hessian_damping adds rho * I to the Lagrangian's Hessian: the solve still converges on the same
// problem (violation <= 1e-4, cost within 10 %: the problem is nonconvex and the other path may end
// in another local optimum, 0.1227 instead of 0.1157 here), other iterates, and shorter steps when rho
// is large.
TEST(SolveApi, HessianDampingSolvesTheSameProblemWithShorterSteps) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const std::vector<double> guess = init::naiveGuess(p);
  SolverOptions o;
  o.max_iterations = 200;
  o.exact_hessian = true;
  const SolveResult plain = solve(p, guess, o);
  o.hessian_damping = 0.01;
  const SolveResult damped = solve(p, guess, o);
  ASSERT_TRUE(plain.stats.converged) << plain.stats.status;
  ASSERT_TRUE(damped.stats.converged) << damped.stats.status;
  EXPECT_LE(damped.stats.final_inf_pr, 1e-4);
  EXPECT_NEAR(damped.stats.final_cost, plain.stats.final_cost, 0.1 * plain.stats.final_cost);
  ASSERT_GE(std::min(plain.stats.per_iteration.size(), damped.stats.per_iteration.size()), 2u);
  EXPECT_NE(damped.stats.per_iteration[1].cost, plain.stats.per_iteration[1].cost) << "the damping changed no step";
  RecordProperty("iterations_undamped", plain.stats.iterations);
  RecordProperty("iterations_damped", damped.stats.iterations);
  // A large damping leaves the first steps nearly pure feasibility corrections: after 3
  // iterations the iterate has moved less from the guess than the undamped one.
  const auto moved = [&](const SolveResult& r) {
    double d = 0.0;
    for (std::size_t i = 0; i < guess.size(); ++i) d += (r.point.x[i] - guess[i]) * (r.point.x[i] - guess[i]);
    return std::sqrt(d);
  };
  SolverOptions capped = o;
  capped.max_iterations = 3;
  capped.return_best_iterate = false;
  capped.hessian_damping = 0.0;
  const double moved_plain = moved(solve(p, guess, capped));
  capped.hessian_damping = 1e3;
  const double moved_damped = moved(solve(p, guess, capped));
  EXPECT_LT(moved_damped, moved_plain) << "undamped " << moved_plain << ", damped " << moved_damped;
  // Bad values are refused, as is a damping without an exact Hessian.
  capped.hessian_damping = -1.0;
  expectThrowsWith([&] { solve(p, guess, capped); }, "hessian_damping");
  capped.hessian_damping = std::nan("");
  expectThrowsWith([&] { solve(p, guess, capped); }, "hessian_damping");
  capped.hessian_damping = 0.01;
  capped.exact_hessian = false;
  expectThrowsWith([&] { solve(p, guess, capped); }, "exact_hessian");
}

// record_iterate_violation: each iterate's own violation, iteration 0 the guess's and the last the
// converged point's; not recorded (NaN) by default.
TEST(SolveApi, IterateViolationsAreRecordedInOurUnits) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  const std::vector<double> guess = init::naiveGuess(p);
  SolverOptions o;
  o.max_iterations = tf.max_iterations;
  const SolveResult plain = solve(p, guess, o);
  ASSERT_FALSE(plain.stats.per_iteration.empty());
  EXPECT_TRUE(std::isnan(plain.stats.per_iteration[0].max_violation));
  o.record_iterate_violation = true;
  const SolveResult r = solve(p, guess, o);
  ASSERT_TRUE(r.stats.converged) << r.stats.status;
  EXPECT_EQ(r.stats.iterations, plain.stats.iterations) << "recording must not change the iterates";
  EXPECT_NEAR(r.stats.per_iteration.front().max_violation, p.maxViolation(guess.data()), 1e-12);
  EXPECT_NEAR(r.stats.per_iteration.back().max_violation, r.stats.final_inf_pr, 1e-12);
  int recorded = 0;
  for (const IterationRecord& it : r.stats.per_iteration) recorded += std::isfinite(it.max_violation) ? 1 : 0;
  EXPECT_GE(recorded, r.stats.iterations);  // every iteration outside a restoration phase
}

// The recorded violation is the inf_pr column Ipopt prints (to its 3 printed digits), while the
// intermediate callback's inf_pr is that of Ipopt's scaled internal problem, another number.
TEST(SolveApi, RecordedViolationIsTheInfPrIpoptPrints) {
  const auto tf = test::loadCase("trot_1.2s_flat");
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, tf.task);
  SolverOptions o;
  o.max_iterations = tf.max_iterations;
  o.exact_hessian = true;
  o.record_iterate_violation = true;
  const std::string log = ::testing::TempDir() + "stride_ipopt_iterations.txt";
  o.ipopt_options = {{"output_file", log}, {"file_print_level", "5"}};
  const SolveResult r = solve(p, init::naiveGuess(p), o);
  std::ifstream in(log);
  ASSERT_TRUE(in.good()) << "Ipopt wrote no " << log;
  std::map<int, double> printed;  // iteration -> printed inf_pr (outside restoration)
  const std::regex row(R"(^\s*(\d+)\s+\S+\s+(\S+)\s+\S+\s+\S+)");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_search(line, m, row)) printed[std::stoi(m[1])] = std::stod(m[2]);
  }
  std::remove(log.c_str());
  int compared = 0, callback_differs = 0;
  for (const IterationRecord& it : r.stats.per_iteration) {
    const auto found = printed.find(it.iteration);
    if (found == printed.end() || std::isnan(it.max_violation)) continue;
    ++compared;
    EXPECT_NEAR(found->second, it.max_violation, 5e-3 * it.max_violation + 1e-300)
        << "iteration " << it.iteration << ": Ipopt printed " << found->second;
    if (std::abs(it.inf_pr - it.max_violation) > 0.05 * it.max_violation) ++callback_differs;
  }
  EXPECT_GE(compared, r.stats.iterations) << "every iteration's printed row was read";
  EXPECT_GT(callback_differs, 0) << "the callback's scaled inf_pr was the printed one at every iteration";
}

TEST(BadTasks, AreRejectedWithAClearMessage) {
  const PlannerModel& m = test::robotModel();
  const PlannerParams params;
  auto base = [&] { return test::loadCase("trot_1.2s_flat").task; };
  Task t = base();
  t.goal.x = 5.0;
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "goal out of reach");
  t = base();
  t.start.linear_velocity.y() = std::nan("");
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "non-finite");
  t = base();
  t.feet[2].position.z() -= 0.1;
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "below the terrain");
  t = base();
  t.horizon = 0.0;
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "horizon");
  t = base();
  t.terrain = nullptr;
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "terrain");
  t = base();
  t.feet[0].phase = FootPhase::kSwing;
  t.feet[0].swing_duration = 0.1;
  t.feet[0].time_in_phase = 0.2;
  expectThrowsWith([&] { TrajectoryProblem p(m, params, t); }, "swing_duration");
  // A guess with NaN is refused by the solver.
  t = base();
  TrajectoryProblem p(m, params, t);
  auto x = init::naiveGuess(p);
  x[5] = std::nan("");
  expectThrowsWith([&] { solve(p, x, SolverOptions{}); }, "not finite");
}

TEST(BadTasks, AHardButValidTaskNeverReturnsASilentlyInfeasiblePlan) {
  Task t = test::loadCase("trot_1.2s_flat").task;
  t.goal.x = 1.7;  // 1.4 m/s: allowed by validation, beyond this gait's reach
  t.goal.yaw = 1.2;
  TrajectoryProblem p(test::robotModel(), PlannerParams{}, t);
  SolverOptions o;
  o.max_iterations = 60;
  const SolveResult r = solve(p, init::naiveGuess(p), o);
  if (r.stats.converged)
    EXPECT_LE(r.stats.final_inf_pr, o.constraint_tolerance);
  else
    EXPECT_FALSE(r.stats.status.empty());
  // The reported violation is the real one at the returned point.
  EXPECT_NEAR(r.stats.final_inf_pr, p.maxViolation(r.point.x.data()), 1e-12);
}

// Foothold keep-outs (PlannerParams::foothold_keep_out): on the trot case's flat ground a box edge
// is put 2 cm ahead of LF's guessed new foothold (and so across RF's path too). The rows are placed
// from the guess on the guess's side with the edge's normal, are linear (FD-checked), and the
// solved footholds keep the margin; without them the solve leaves LF within 2 cm of the edge.
TEST(SolveApi, FootholdKeepOutsHoldNewFootholdsOffATerrainEdge) {
  auto tf = test::loadCase("trot_1.2s_flat");
  PlannerParams params;
  params.foothold_keep_out = 0.05;
  // Where LF's new foothold is guessed on flat ground.
  double lf_x = 0.0;
  {
    TrajectoryProblem flat(test::robotModel(), params, tf.task);
    const auto x = init::naiveGuess(flat);
    lf_x = x[static_cast<size_t>(flat.layout()->footVar(0, foot_var::kStance2Pos))];
    EXPECT_TRUE(flat.placeFootholdKeepOuts(x.data()).empty()) << "flat ground: no edges";
  }
  const double edge_x = lf_x + 0.02;
  const double ground = tf.task.terrain->height(lf_x, 0.0);
  terrain::Box box;
  box.center = Eigen::Vector3d(edge_x + 1.0, 0.0, ground + 0.04);
  box.size = Eigen::Vector3d(2.0, 4.0, 0.08);
  tf.task.terrain = std::make_shared<terrain::BoxTerrain>(ground, std::vector<terrain::Box>{box}, 0.01);

  auto solveWith = [&](double keep_out, std::vector<FootholdKeepOut>* placed) {
    PlannerParams pp;
    pp.foothold_keep_out = keep_out;
    TrajectoryProblem p(test::robotModel(), pp, tf.task);
    const auto x0 = init::naiveGuess(p);
    if (placed) *placed = p.placeFootholdKeepOuts(x0.data());
    SolverOptions o = coldStartOptions();
    o.max_iterations = 300;
    const SolveResult r = solve(p, x0, o);
    EXPECT_TRUE(r.stats.converged) << r.stats.status << " inf_pr " << r.stats.final_inf_pr << " in " << r.stats.worst_group;
    std::array<double, kNumFeet> x2{};
    for (int i = 0; i < kNumFeet; ++i) x2[static_cast<size_t>(i)] = r.point.x[static_cast<size_t>(p.layout()->footVar(i, foot_var::kStance2Pos))];
    return x2;
  };
  std::vector<FootholdKeepOut> placed;
  const auto with = solveWith(0.05, &placed);
  const auto without = solveWith(0.0, nullptr);
  ASSERT_FALSE(placed.empty());
  bool lf = false;
  for (const FootholdKeepOut& k : placed) {
    EXPECT_NEAR(k.edge_point.x(), edge_x, 0.01) << "the edge found where the box starts";
    EXPECT_NEAR(std::abs(k.normal.x()), 1.0, 1e-6) << "the edge's normal";
    EXPECT_NEAR(k.normal.y(), 0.0, 1e-6);
    if (k.foot == 0) {
      lf = true;
      EXPECT_LT(k.normal.x(), 0.0) << "LF's guess is before the edge: kept before it";
    }
    // Solved: on the guess's side, at least the margin from the edge (a foot guessed past it stays past it).
    const Vec2 p2(with[static_cast<size_t>(k.foot)], k.edge_point.y());
    EXPECT_GE(k.normal.dot(p2 - k.edge_point), 0.05 - 2e-3) << "foot " << k.foot;
  }
  EXPECT_TRUE(lf) << "LF's foothold, 2 cm before the edge, gets a keep-out";
  std::printf("keep-outs %zu; LF foothold %.3f m before the edge with them, %.3f m without\n", placed.size(),
              edge_x - with[0], edge_x - without[0]);
  // Without them LF lands elsewhere (measured: 7.5 cm onto the box), so the rows did the work.
  EXPECT_GT(std::abs(with[0] - without[0]), 0.02);

  // Linear rows: FD Jacobian of the whole problem with them placed, and bounds only where placed.
  PlannerParams pp;
  pp.foothold_keep_out = 0.05;
  TrajectoryProblem p(test::robotModel(), pp, tf.task);
  const auto x0 = init::naiveGuess(p);
  std::vector<double> lo(p.numConstraints()), hi(p.numConstraints());
  p.constraintBounds(lo.data(), hi.data());
  const RowGroup* rows = nullptr;
  for (const auto& g : p.rowGroups())
    if (g.name == "foothold_keep_out") rows = &g;
  ASSERT_NE(rows, nullptr);
  EXPECT_EQ(rows->count, 16);
  for (int r = rows->begin; r < rows->begin + rows->count; ++r) EXPECT_LT(lo[static_cast<size_t>(r)], -1e19) << "free until placed";
  const size_t n = p.placeFootholdKeepOuts(x0.data()).size();
  p.constraintBounds(lo.data(), hi.data());
  size_t bounded = 0;
  for (int r = rows->begin; r < rows->begin + rows->count; ++r) bounded += lo[static_cast<size_t>(r)] > -1e19;
  EXPECT_EQ(bounded, n);
  std::vector<double> vals(p.jacobianRows().size()), gp(p.numConstraints()), gm(p.numConstraints());
  p.jacobianValues(x0.data(), vals.data());
  double worst = 0.0;
  for (size_t k = 0; k < vals.size(); ++k) {
    const int r = p.jacobianRows()[k], c = p.jacobianCols()[k];
    if (r < rows->begin || r >= rows->begin + rows->count) continue;
    auto x = x0;
    x[static_cast<size_t>(c)] += 1e-6;
    p.constraints(x.data(), gp.data());
    x[static_cast<size_t>(c)] -= 2e-6;
    p.constraints(x.data(), gm.data());
    worst = std::max(worst, std::abs((gp[static_cast<size_t>(r)] - gm[static_cast<size_t>(r)]) / 2e-6 - vals[k]));
  }
  EXPECT_LE(worst, 1e-8);

  // A riser ahead of a hind foot (its knee points forwards): foothold_keep_out_riser * rise +
  // shank_radius instead of the margin; the front feet's edges keep the margin.
  {
    auto th = test::loadCase("trot_1.2s_flat");
    PlannerParams rp;
    rp.foothold_keep_out = 0.05;
    rp.foothold_keep_out_riser = 0.92;
    TrajectoryProblem flat(test::robotModel(), rp, th.task);
    const auto xf = init::naiveGuess(flat);
    const double lh_x = xf[static_cast<size_t>(flat.layout()->footVar(2, foot_var::kStance2Pos))];
    terrain::Box riser;
    riser.center = Eigen::Vector3d(lh_x + 0.04 + 0.15, 0.0, ground + 0.06);
    riser.size = Eigen::Vector3d(0.30, 4.0, 0.12);  // 0.12 m high, from 4 cm ahead of LH to 34 cm ahead
    th.task.terrain = std::make_shared<terrain::BoxTerrain>(ground, std::vector<terrain::Box>{riser}, 0.01);
    TrajectoryProblem hp(test::robotModel(), rp, th.task);
    const auto xh = init::naiveGuess(hp);
    int hind = 0;
    for (const FootholdKeepOut& k : hp.placeFootholdKeepOuts(xh.data())) {
      const double keep = k.offset - k.normal.dot(k.edge_point);
      if (k.foot >= 2 && k.normal.x() < 0.0) {
        ++hind;
        EXPECT_NEAR(keep, 0.92 * 0.12 + rp.shank_radius, 2e-3) << "hind foot " << k.foot << " before a 0.12 m riser";
      } else {
        EXPECT_NEAR(keep, 0.05, 1e-9) << "foot " << k.foot << ": the plain margin";
      }
    }
    EXPECT_GE(hind, 1) << "LH (and RH, level with it) keep off the riser ahead";
  }
}

// A step in place before an edge ahead (a foot pinned there by its keep-out rows while the base
// goes on) is moved past the edge in the guess, and the rows then keep it there.
TEST(SolveApi, PinnedFootholdsBeforeAnEdgeAreMovedPastIt) {
  auto tf = test::loadCase("trot_1.2s_flat");
  constexpr int kLH = 2;
  double lh_x = 0.0, lh_y = 0.0;
  {
    TrajectoryProblem flat(test::robotModel(), PlannerParams{}, tf.task);
    const auto x = init::naiveGuess(flat);
    lh_x = x[static_cast<size_t>(flat.layout()->footVar(kLH, foot_var::kStance1Pos))];
    lh_y = x[static_cast<size_t>(flat.layout()->footVar(kLH, foot_var::kStance1Pos + 1))];
  }
  const double ground = tf.task.terrain->height(lh_x, lh_y);
  const double edge_x = lh_x + 0.06;
  terrain::Box step;  // 5 cm high, 26 cm deep, under LH's side only (the other feet stay on the ground)
  step.center = Eigen::Vector3d(edge_x + 0.13, lh_y + 0.05, ground + 0.025);
  step.size = Eigen::Vector3d(0.26, 0.30, 0.05);
  tf.task.terrain = std::make_shared<terrain::BoxTerrain>(ground, std::vector<terrain::Box>{step}, 0.01);

  auto pinnedGuess = [&](const TrajectoryProblem& p) {
    auto x = init::naiveGuess(p);
    const int b = p.layout()->feet[kLH].offset;
    for (int d = 0; d < 3; ++d) x[static_cast<size_t>(b + foot_var::kStance2Pos + d)] = x[static_cast<size_t>(b + foot_var::kStance1Pos + d)];
    return x;
  };
  PlannerParams off;
  off.foothold_keep_out = 0.05;
  {
    TrajectoryProblem p(test::robotModel(), off, tf.task);
    auto x = pinnedGuess(p);
    const auto before = x;
    EXPECT_EQ(p.crossPinnedFootholds(x.data()), 0) << "foothold_keep_out_cross 0: off";
    EXPECT_EQ(x, before);
    // Without it the rows hold LH before the edge, where it was guessed: pinned.
    p.placeFootholdKeepOuts(x.data());
    SolverOptions o = coldStartOptions();
    o.max_iterations = 300;
    const SolveResult r = solve(p, x, o);
    const double lh2 = r.point.x[static_cast<size_t>(p.layout()->footVar(kLH, foot_var::kStance2Pos))];
    std::printf("without: LH lands %.3f m before the edge\n", edge_x - lh2);
    EXPECT_GE(edge_x - lh2, 0.05 - 2e-3);
  }
  PlannerParams on = off;
  on.foothold_keep_out_cross = 0.03;
  {
    // A goal where LH stands before the edge (a robot stopping there): it steps in place and stays.
    auto stop = tf.task;
    stop.goal.x = stop.start.position.x();
    stop.goal.y = stop.start.position.y();
    stop.goal.yaw = stop.start.euler[2];
    TrajectoryProblem p(test::robotModel(), on, stop);
    auto x = pinnedGuess(p);
    EXPECT_EQ(p.crossPinnedFootholds(x.data()), 0) << "no goal past the edge";
  }
  TrajectoryProblem p(test::robotModel(), on, tf.task);
  auto x = pinnedGuess(p);
  const auto before = x;
  ASSERT_EQ(p.crossPinnedFootholds(x.data()), 1) << "LH steps in place 6 cm before the edge; the other feet step on";
  const int b = p.layout()->feet[kLH].offset;
  EXPECT_NEAR(x[static_cast<size_t>(b + foot_var::kStance2Pos)], edge_x + 0.05 + 0.02, 0.01) << "past the edge by the margin + 2 cm";
  EXPECT_NEAR(x[static_cast<size_t>(b + foot_var::kStance2Pos + 2)], ground + 0.05 + test::robotModel().foot_radius, 1e-6) << "on the step";
  EXPECT_GT(x[static_cast<size_t>(b + foot_var::kApexPos + 2)], ground + 0.05 + test::robotModel().foot_radius) << "apex above the step";
  for (int i = 0; i < kNumFeet; ++i) {
    if (i == kLH) continue;
    const FootLayout& f = p.layout()->feet[static_cast<size_t>(i)];
    for (int k = 0; k < f.size; ++k) EXPECT_EQ(x[static_cast<size_t>(f.offset + k)], before[static_cast<size_t>(f.offset + k)]) << "foot " << i;
  }
  bool kept_past = false;
  for (const FootholdKeepOut& k : p.placeFootholdKeepOuts(x.data()))
    if (k.foot == kLH && k.normal.x() > 0.9) kept_past = true;
  EXPECT_TRUE(kept_past) << "LH's row keeps it on the step";
  SolverOptions o = coldStartOptions();
  o.max_iterations = 300;
  const SolveResult r = solve(p, x, o);
  EXPECT_TRUE(r.stats.converged) << r.stats.status << " inf_pr " << r.stats.final_inf_pr << " in " << r.stats.worst_group;
  const double lh2 = r.point.x[static_cast<size_t>(b + foot_var::kStance2Pos)];
  std::printf("LH lands %.3f m past the edge\n", lh2 - edge_x);
  EXPECT_GE(lh2 - edge_x, 0.05 - 2e-3) << "LH lands on the step, the margin from its edge";
}
