#include <stride/lmtr_tools/expert.hpp>
#include <stride/lmtr_tools/lmtr_bench.hpp>

#include <stride/init/naive_guess.hpp>
#include <stride/lmtr/crc32.hpp>
#include <stride/lmtr/initializer.hpp>
#include <stride/planner/kkt_ldl.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <numeric>
#include <random>

namespace stride::lmtr_tools {
namespace {

using nlohmann::json;

struct BenchOptions {
  std::string model;
  lmtr::TaskKind kind = lmtr::TaskKind::kFlat;
  int tasks = 8;
  int first_task = 0;
  // Diagnosis: both guesses start from the converged solution's duals of the cycle's problem
  // (solved long from the LMTR guess), to see what dual information alone could buy.
  bool oracle_duals = false;
  // Diagnosis, not LMTR: z is the expert pair's z whose decoded tau is nearest to the expert's own
  // tau of the cycle (the best any look-up over the pairs could choose), an upper bound for z selection.
  bool oracle_z = false;  // tasks first_task .. first_task + tasks - 1 of the seed (to look at a few)
  // Diagnosis, not LMTR (>= 0: on): the "decoded" segment is expert + A (decoded - expert), with
  // the cycle's expert tau: A = 0 a perfect regressor, 1 LMTR itself, 0.5 a regressor with half
  // its error. Its goal, timing and footholds make the problem, as a decode's would.
  double oracle_blend = -1.0;
  int cycles = 3;
  int max_iterations = 40;
  std::uint64_t seed = 1000;      // held out: training data uses other seeds
  double acceptable_inf_pr = 1e-3;
  int decoder_runs = 2000;
  bool json_only = false;
  bool diagnose = false;
  lmtr::LmtrGuessOptions guess;  // per constraint group violation of each guess (stderr)
  std::string out_json, png;
  std::vector<std::pair<std::string, std::string>> ipopt_options;  // applied to every solve
  bool exact_hessian = false;
  bool cost_hessian = false;   // SolverOptions::objective_only_hessian (with --exact-hessian)
  double force_scale = 0.0;    // SolverOptions::force_variable_scale of every solve (0: off)
  double hessian_damping = 0.0;  // SolverOptions::hessian_damping (with --exact-hessian)
  double warm_start_mu = 0.0;  // > 0: SolverOptions::warm_start with this mu_init
  // Where the receding-horizon tasks come from: "expert" (default): the segments of held-out
  // expert chains (the training data's generator with another seed, so the same distribution
  // of tasks, none of them trained on); "lmtr": each cycle starts from the previous cycle's
  // LMTR-refined plan after one period (the paper's numerical trials, Fig. 6), which ends a
  // task's chain at the first refinement that does not converge.
  std::string chain = "expert";
  // > 1: LMTR decodes with the z of each of the `candidates` nearest expert pairs and keeps the
  // candidate whose post-processed guess has the smallest violation (`select`: "max" row or "l1").
  // Measured worse than the nearest pair's z (models/README.md, session 12): a smaller starting
  // violation does not mean fewer iterations.
  int candidates = 1;
  std::string select = "max";
  bool print_curves = false;  // each run's inf_pr and own violation per iteration (stderr)
  // The KKT solver keeps one elimination order per pattern for the whole process (kkt_ldl.hpp),
  // made from the values of the first solve that met it, so a cycle's counts depend on the solves
  // before it. With this, its cache is cleared before each task's expert chain and before each
  // of a cycle's refinements: every run's order is made from its own guess, and a cycle gives the
  // same counts alone or after others.
  bool fresh_kkt_analysis = false;
};

const char* kUsage =
    "usage: stride_bench lmtr --model FILE [--kind flat|terrain] [--tasks N] [--first-task I] [--cycles N] [--max-iter N]\n"
    "                         [--seed S] [--acceptable-inf-pr X] [--decoder-runs N] [--json] [--out-json F] [--png F]\n"
    "                         [--ipopt name=value]...  (Ipopt options for every solve of both initializers)\n"
    "                         [--c2] [--force-fit] [--force-ridge R] [--diagnose] [--oracle-z]\n"
    "                         [--exact-hessian] [--warm-start-mu MU] [--force-scale S] [--snap-bounds F] [--chain expert|lmtr] [--oracle-duals]\n"
    "                         [--candidates K] [--select max|l1] [--cost-hessian] [--print-curves] [--fresh-kkt-analysis]\n"
    "                         [--oracle-blend A] [--final-state pose|full] [--hessian-damping RHO]\n"
    "  --final-state: the refined problem's goal is LMTR's decoded final pose (x, y, yaw; default) or\n"
    "                 its whole final base state (pose, height, roll, pitch, velocity, Euler rates)";

double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// Largest bound violation of each constraint group at x.
std::string groupViolations(const planner::TrajectoryProblem& p, const std::vector<double>& x) {
  std::vector<double> g(static_cast<std::size_t>(p.numConstraints())), lo(g.size()), hi(g.size());
  p.constraints(x.data(), g.data());
  p.constraintBounds(lo.data(), hi.data());
  std::string out;
  for (const auto& grp : p.rowGroups()) {
    double worst = 0.0;
    for (int r = grp.begin; r < grp.begin + grp.count; ++r) {
      const auto u = static_cast<std::size_t>(r);
      worst = std::max({worst, lo[u] - g[u], g[u] - hi[u]});
    }
    char buf[96];
    std::snprintf(buf, sizeof(buf), " %s=%.3g", grp.name.c_str(), worst);
    out += buf;
  }
  return out;
}

double sumViolation(const planner::TrajectoryProblem& p, const std::vector<double>& x) {
  std::vector<double> g(static_cast<std::size_t>(p.numConstraints())), lo(g.size()), hi(g.size());
  p.constraints(x.data(), g.data());
  p.constraintBounds(lo.data(), hi.data());
  double sum = 0.0;
  for (std::size_t r = 0; r < g.size(); ++r) sum += std::max({0.0, lo[r] - g[r], g[r] - hi[r]});
  return sum;
}

// Iterations until Ipopt's inf_pr first falls to the threshold (-1: never).
int iterationsTo(const planner::SolverStats& s, double threshold) {
  for (const auto& r : s.per_iteration)
    if (r.inf_pr <= threshold) return r.iteration;
  return -1;
}

// Iterations until the iterate's own max constraint violation first falls to the threshold.
int iterationsToViolation(const planner::SolverStats& s, double threshold) {
  for (const auto& r : s.per_iteration)
    if (r.max_violation <= threshold) return r.iteration;
  return -1;
}

struct Curves {
  std::vector<std::vector<double>> cost, inf_pr, violation;  // per run, per iteration
  std::vector<int> to_acceptable, iterations, to_acceptable_violation;
  std::vector<double> cost_at_acceptable;  // the cost of the first acceptable iterate (NaN: never)
  int converged = 0;
  std::vector<double> solve_ms;
  void add(const planner::SolveResult& r, double threshold) {
    const int at = iterationsTo(r.stats, threshold);
    double c_at = std::numeric_limits<double>::quiet_NaN();
    for (const auto& it : r.stats.per_iteration)
      if (it.iteration == at) c_at = it.cost;
    cost_at_acceptable.push_back(c_at);
    std::vector<double> c, p;
    for (const auto& it : r.stats.per_iteration) {
      c.push_back(it.cost);
      p.push_back(it.inf_pr);
    }
    cost.push_back(c);
    inf_pr.push_back(p);
    std::vector<double> v;
    // Not recorded (restoration phase): counted as not acceptable, +inf keeps the medians ordered.
    for (const auto& it : r.stats.per_iteration)
      v.push_back(std::isnan(it.max_violation) ? std::numeric_limits<double>::infinity() : it.max_violation);
    violation.push_back(v);
    to_acceptable_violation.push_back(iterationsToViolation(r.stats, threshold));
    to_acceptable.push_back(iterationsTo(r.stats, threshold));
    iterations.push_back(r.stats.iterations);
    converged += r.stats.converged ? 1 : 0;
    solve_ms.push_back(r.stats.solve_ms);
  }
  // Mean over runs at each iteration; a run that stopped (converged) counts with its last value.
  // Median over runs at each iteration (a few diverging runs dominate the mean curve).
  static std::vector<double> median(const std::vector<std::vector<double>>& runs, int length) {
    std::vector<double> m(static_cast<std::size_t>(length), 0.0), at;
    for (int i = 0; i < length; ++i) {
      at.clear();
      for (const auto& r : runs)
        if (!r.empty()) at.push_back(r[std::min(r.size() - 1, static_cast<std::size_t>(i))]);
      m[static_cast<std::size_t>(i)] = percentile(at, 0.5);
    }
    return m;
  }
  // First iteration at which a curve is at or below the threshold (-1: never).
  static int crossing(const std::vector<double>& curve, double threshold) {
    for (std::size_t i = 0; i < curve.size(); ++i)
      if (curve[i] <= threshold) return static_cast<int>(i);
    return -1;
  }
  static std::vector<double> mean(const std::vector<std::vector<double>>& runs, int length) {
    std::vector<double> m(static_cast<std::size_t>(length), 0.0);
    int n = 0;
    for (const auto& r : runs) {
      if (r.empty()) continue;
      ++n;
      for (int i = 0; i < length; ++i) m[static_cast<std::size_t>(i)] += r[std::min(r.size() - 1, static_cast<std::size_t>(i))];
    }
    for (double& v : m) v /= std::max(n, 1);
    return m;
  }
  json summary(int length, double threshold) const {
    std::vector<double> reached, censored, costs;
    int never = 0;
    for (std::size_t r = 0; r < to_acceptable.size(); ++r) {
      const int t = to_acceptable[r];
      // Censored: a run that never gets there counts as one iteration past the cap (a lower bound).
      censored.push_back(t >= 0 ? t : length);
      if (t >= 0) {
        reached.push_back(t);
        costs.push_back(cost_at_acceptable[r]);
      } else {
        ++never;
      }
    }
    const std::vector<double> mean_inf = mean(inf_pr, length), median_inf = median(inf_pr, length);
    std::vector<double> its(iterations.begin(), iterations.end());
    // Other thresholds from the recorded curves: mean iterations over the runs that got there.
    json by_threshold = json::object();
    for (double th : {1e-2, 1e-3, 1e-4}) {
      std::vector<double> got;
      int missed = 0;
      for (const auto& run : inf_pr) {
        const auto it = std::find_if(run.begin(), run.end(), [&](double v) { return v <= th; });
        if (it == run.end()) ++missed;
        else got.push_back(static_cast<double>(it - run.begin()));
      }
      // Settled: the first iteration from which inf_pr stays at or below the threshold to the
      // end of the run (a run that dips below and diverges again does not count as there).
      std::vector<double> settled;
      int unsettled = 0;
      for (const auto& run : inf_pr) {
        int from = static_cast<int>(run.size());
        while (from > 0 && run[static_cast<std::size_t>(from - 1)] <= th) --from;
        if (from == static_cast<int>(run.size())) ++unsettled;
        else settled.push_back(from);
      }
      char key[16];
      std::snprintf(key, sizeof(key), "%.0e", th);
      by_threshold[key] = json{{"mean", got.empty() ? -1.0 : std::accumulate(got.begin(), got.end(), 0.0) / static_cast<double>(got.size())},
                               {"median", percentile(got, 0.5)}, {"never", missed},
                               {"settled_mean", settled.empty() ? -1.0 : std::accumulate(settled.begin(), settled.end(), 0.0) / static_cast<double>(settled.size())},
                               {"settled_median", percentile(settled, 0.5)}, {"never_settled", unsettled}};
    }
    // The same first crossing measured on the iterate's unscaled max constraint violation
    // (TrajectoryProblem::maxViolation; it is the inf_pr column Ipopt prints) instead of the
    // callback's scaled inf_pr.
    std::vector<double> v_censored, v_reached, v_costs;
    int v_never = 0;
    for (std::size_t r = 0; r < to_acceptable_violation.size(); ++r) {
      const int t = to_acceptable_violation[r];
      v_censored.push_back(t >= 0 ? t : length);
      if (t >= 0) {
        v_reached.push_back(t);
        v_costs.push_back(cost[r][static_cast<std::size_t>(std::min<int>(t, static_cast<int>(cost[r].size()) - 1))]);
      } else {
        ++v_never;
      }
    }
    // Restoration-phase iterations have no recorded violation (+inf): the mean curve carries the
    // last recorded value forward over them.
    std::vector<std::vector<double>> carried = violation;
    for (auto& run : carried)
      for (std::size_t i = 0; i < run.size(); ++i)
        if (!std::isfinite(run[i])) run[i] = i > 0 ? run[i - 1] : std::numeric_limits<double>::quiet_NaN();
    const std::vector<double> v_mean = mean(carried, length), v_median = median(violation, length);
    const json by_violation{
        {"censored_mean", v_censored.empty() ? -1.0 : std::accumulate(v_censored.begin(), v_censored.end(), 0.0) / static_cast<double>(v_censored.size())},
        {"median", percentile(v_reached, 0.5)},
        {"never", v_never},
        {"iterations", to_acceptable_violation},
        {"cost_at_acceptable_median", percentile(v_costs, 0.5)},
        {"mean_curve", v_mean},
        {"median_curve", v_median},
        {"mean_curve_reaches_acceptable_at", crossing(v_mean, threshold)},
        {"median_curve_reaches_acceptable_at", crossing(v_median, threshold)}};
    return json{{"iterations_to_inf_pr", by_threshold},{"runs", cost.size()},
                {"iterations_to_acceptable_violation", by_violation},
                {"converged", converged},
                {"mean_cost", mean(cost, length)},
                {"mean_inf_pr", mean_inf},
                {"median_cost", median(cost, length)},
                {"median_inf_pr", median_inf},
                {"mean_curve_reaches_acceptable_at", crossing(mean_inf, threshold)},
                {"median_curve_reaches_acceptable_at", crossing(median_inf, threshold)},
                {"iterations_to_acceptable_censored_mean",
                 censored.empty() ? -1.0 : std::accumulate(censored.begin(), censored.end(), 0.0) / static_cast<double>(censored.size())},
                {"cost_at_acceptable_median", percentile(costs, 0.5)},
                {"iterations_to_acceptable", to_acceptable},
                {"iterations_to_acceptable_mean", reached.empty() ? -1.0 : std::accumulate(reached.begin(), reached.end(), 0.0) / static_cast<double>(reached.size())},
                {"iterations_to_acceptable_median", percentile(reached, 0.5)},
                {"never_acceptable", never},
                {"iterations_mean", its.empty() ? 0.0 : std::accumulate(its.begin(), its.end(), 0.0) / static_cast<double>(its.size())},
                {"solve_ms_median", percentile(solve_ms, 0.5)}};
  }
};

// 95 % interval of the ratio of LMTR's to the heuristic's censored mean iterations, resampling
// whole tasks (their cycles share a chain) with replacement; a fixed seed keeps the JSON
// reproducible. {-1, -1} with fewer than two tasks.
std::pair<double, double> ratioInterval(const std::vector<int>& run_task, const std::vector<int>& lmtr,
                                        const std::vector<int>& heuristic, int censor) {
  std::vector<int> tasks(run_task);
  std::sort(tasks.begin(), tasks.end());
  tasks.erase(std::unique(tasks.begin(), tasks.end()), tasks.end());
  if (tasks.size() < 2) return {-1.0, -1.0};
  std::vector<double> sum_l(tasks.size(), 0.0), sum_h(tasks.size(), 0.0);
  for (std::size_t r = 0; r < run_task.size(); ++r) {
    const auto k = static_cast<std::size_t>(std::lower_bound(tasks.begin(), tasks.end(), run_task[r]) - tasks.begin());
    sum_l[k] += lmtr[r] >= 0 ? lmtr[r] : censor;
    sum_h[k] += heuristic[r] >= 0 ? heuristic[r] : censor;
  }
  std::mt19937 rng(12345);
  std::uniform_int_distribution<std::size_t> pick(0, tasks.size() - 1);
  std::vector<double> ratios;
  for (int b = 0; b < 2000; ++b) {
    double l = 0.0, h = 0.0;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const std::size_t k = pick(rng);
      l += sum_l[k];
      h += sum_h[k];
    }
    if (h > 0.0) ratios.push_back(l / h);
  }
  return {percentile(ratios, 0.025), percentile(ratios, 0.975)};
}

BenchOptions parse(const std::vector<std::string>& args) {
  BenchOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    // Options without a value.
    const std::pair<const char*, bool*> flags[] = {
        {"--json", &o.json_only},           {"--exact-hessian", &o.exact_hessian},
        {"--oracle-duals", &o.oracle_duals}, {"--cost-hessian", &o.cost_hessian},
        {"--fresh-kkt-analysis", &o.fresh_kkt_analysis}, {"--print-curves", &o.print_curves},
        {"--oracle-z", &o.oracle_z},         {"--diagnose", &o.diagnose}};
    const auto flag = std::find_if(std::begin(flags), std::end(flags), [&](const auto& f) { return a == f.first; });
    if (flag != std::end(flags)) {
      *flag->second = true;
      continue;
    }
    if (a == "--c2" || a == "--no-c2") {
      o.guess.make_base_c2 = a == "--c2";
      continue;
    }
    if (a == "--force-fit" || a == "--no-force-fit") {
      o.guess.fit_forces = a == "--force-fit";
      continue;
    }
    if (i + 1 >= args.size()) throw std::invalid_argument("unknown option or missing value: '" + a + "'");
    const std::string v = args[++i];
    if (a == "--model") o.model = v;
    else if (a == "--kind") o.kind = lmtr::parseTaskKind(v);
    else if (a == "--tasks") o.tasks = std::stoi(v);
    else if (a == "--first-task") o.first_task = std::stoi(v);
    else if (a == "--cycles") o.cycles = std::stoi(v);
    else if (a == "--max-iter") o.max_iterations = std::stoi(v);
    else if (a == "--seed") o.seed = std::stoull(v);
    else if (a == "--acceptable-inf-pr") o.acceptable_inf_pr = std::stod(v);
    else if (a == "--decoder-runs") o.decoder_runs = std::stoi(v);
    else if (a == "--out-json") o.out_json = v;
    else if (a == "--warm-start-mu") o.warm_start_mu = std::stod(v);
    else if (a == "--force-scale") o.force_scale = std::stod(v);
    else if (a == "--hessian-damping") o.hessian_damping = std::stod(v);
    else if (a == "--chain") {
      if (v != "expert" && v != "lmtr") throw std::invalid_argument("--chain must be 'expert' or 'lmtr'");
      o.chain = v;
    }
    else if (a == "--force-ridge") o.guess.force_ridge = std::stod(v);
    else if (a == "--snap-bounds") o.guess.snap_bound_fraction = std::stod(v);
    else if (a == "--candidates") o.candidates = std::stoi(v);
    else if (a == "--oracle-blend") {
      o.oracle_blend = std::stod(v);
      if (!(o.oracle_blend >= 0.0 && o.oracle_blend <= 1.0)) throw std::invalid_argument("--oracle-blend must be in [0, 1]");
    }
    else if (a == "--select") {
      if (v != "max" && v != "l1") throw std::invalid_argument("--select must be 'max' or 'l1'");
      o.select = v;
    }
    else if (a == "--final-state") {
      if (v != "pose" && v != "full") throw std::invalid_argument("--final-state must be 'pose' or 'full'");
      o.guess.pin_final_state = v == "full";
    }
    else if (a == "--png") o.png = v;
    else if (a == "--ipopt") {
      const auto eq = v.find('=');
      if (eq == std::string::npos) throw std::invalid_argument("--ipopt needs name=value");
      o.ipopt_options.emplace_back(v.substr(0, eq), v.substr(eq + 1));
    }
    else throw std::invalid_argument("unknown option '" + a + "'");
  }
  if (o.model.empty()) throw std::invalid_argument("--model FILE is required");
  if (!(o.guess.snap_bound_fraction >= 0.0 && o.guess.snap_bound_fraction < 0.5))
    throw std::invalid_argument("--snap-bounds must be in [0, 0.5)");
  if (!(o.force_scale >= 0.0) || !std::isfinite(o.force_scale)) throw std::invalid_argument("--force-scale must be >= 0 (0: off)");
  if (o.first_task < 0) throw std::invalid_argument("--first-task must be >= 0");
  if (o.candidates < 1) throw std::invalid_argument("--candidates must be >= 1");
  if (o.candidates > 1 && o.oracle_z) throw std::invalid_argument("--candidates and --oracle-z choose z differently: give one");
  if (o.oracle_blend >= 0.0 && (o.oracle_z || o.candidates > 1))
    throw std::invalid_argument("--oracle-blend replaces the decode: not with --oracle-z or --candidates");
  if (o.oracle_blend >= 0.0 && o.chain != "expert") throw std::invalid_argument("--oracle-blend needs --chain expert (the expert's tau)");
  if (o.cost_hessian && !o.exact_hessian) throw std::invalid_argument("--cost-hessian needs --exact-hessian");
  if (!(o.hessian_damping >= 0.0) || !std::isfinite(o.hessian_damping))
    throw std::invalid_argument("--hessian-damping must be >= 0 (0: off)");
  if (o.hessian_damping > 0.0 && !o.exact_hessian) throw std::invalid_argument("--hessian-damping needs --exact-hessian");
  if (o.tasks < 1 || o.cycles < 1 || o.max_iterations < 1 || o.decoder_runs < 1)
    throw std::invalid_argument("--tasks, --cycles, --max-iter and --decoder-runs must be >= 1");
  return o;
}

}  // namespace

int runLmtrBench(const std::vector<std::string>& args) {
  BenchOptions o;
  try {
    o = parse(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stride_bench lmtr: %s\n%s\n", e.what(), kUsage);
    return 2;
  }
  try {
    auto lmtr_init = lmtr::LmtrInitializer::fromFile(o.model, o.kind);
    lmtr_init->guessOptions() = o.guess;
    const planner::PlannerModel model =
        planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
    const planner::PlannerParams params;
    ExpertOptions eo;
    eo.kind = o.kind;
    eo.seed = o.seed;
    // Held out: the tasks' seed must not be one the model's training data was generated with.
    json training_seeds = json::array();
    {
      const json meta = json::parse(lmtr_init->model().metadata_json);
      if (meta.contains("dataset_generator"))
        for (const json& g : meta["dataset_generator"])
          if (g.contains("seed")) training_seeds.push_back(g["seed"]);
      for (const json& seed : training_seeds)
        if (seed.is_number_unsigned() && seed.get<std::uint64_t>() == o.seed)
          throw std::invalid_argument("--seed " + std::to_string(o.seed) +
                                      " is a seed of the model's training data: the tasks would not be held out");
    }

    // Which file was measured: its path as given, size and the CRC-32 (zlib.crc32) of its content
    // before the trailing checksum, i.e. the checksum the file stores. (The CRC of the whole file,
    // checksum included, is CRC-32's residue 2144df1c for every valid model: it named none.)
    json model_file;
    {
      std::ifstream in(o.model, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      char crc[9];
      std::snprintf(crc, sizeof crc, "%08x",
                    static_cast<unsigned>(lmtr::crc32(bytes.data(), bytes.size() >= 4 ? bytes.size() - 4 : 0)));
      model_file = {{"file", o.model}, {"bytes", bytes.size()}, {"crc32", crc}};
    }

    // Decoder (look-up + decode) time on the x of real tasks.
    std::vector<double> decode_ms, decode_cpu_ms;
    {
      const ShTask sh = sampleShTask(eo, 0);
      const ExpertSegment seg = segmentTask(sh, initialTask(model, sh), 0.0, eo, params);
      Eigen::VectorXd x(lmtr::xDim(o.kind));
      lmtr::encodeTask(seg.task, seg.gamma, seg.features, o.kind, x);
      for (int r = 0; r < o.decoder_runs; ++r) {
        x[2] = 0.001 * (r % 100);
        const double c0 = threadCpuMs();
        const auto t0 = std::chrono::steady_clock::now();
        lmtr_init->decodeX(x);
        decode_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        decode_cpu_ms.push_back(threadCpuMs() - c0);
      }
    }
    json decoder{{"name", "lmtr_decoder"},
                 {"runs", o.decoder_runs},
                 {"median_ms", percentile(decode_ms, 0.5)},
                 {"p99_ms", percentile(decode_ms, 0.99)},
                 {"max_ms", percentile(decode_ms, 1.0)},
                 // CPU time of this thread per call: what the call costs, without the time the
                 // thread spent preempted on a loaded machine (wall-clock p99/max include that).
                 {"cpu_median_ms", percentile(decode_cpu_ms, 0.5)},
                 {"cpu_p99_ms", percentile(decode_cpu_ms, 0.99)},
                 {"cpu_max_ms", percentile(decode_cpu_ms, 1.0)},
                 {"model", model_file},
                 {"pairs", lmtr_init->model().numPairs()},
                 {"x_dim", lmtr_init->model().x_dim},
                 {"tau_dim", lmtr_init->model().tau_dim}};

    // Fig. 7.
    planner::SolverOptions so;
    so.max_iterations = o.max_iterations;
    so.ipopt_options = o.ipopt_options;
    so.exact_hessian = o.exact_hessian;
    so.objective_only_hessian = o.cost_hessian;
    so.hessian_damping = o.hessian_damping;
    so.force_variable_scale = o.force_scale;
    so.record_iterate_violation = true;
    if (o.warm_start_mu > 0.0) {
      so.warm_start = true;
      so.warm_start_mu = o.warm_start_mu;
    }
    Curves lm, heur, naive;
    int cycles_run = 0, prepare_failures = 0;
    std::vector<int> run_task;  // the task of each run (cycles of one task are not independent)
    std::vector<double> init_ms;
    int expert_segments = 0, expert_tasks_short = 0;
    std::unique_ptr<lmtr::LmtrDecoder> oracle_decoder;
    std::vector<double> oracle_distance, lookup_distance;
    int candidate_not_nearest = 0;  // cycles where another pair's z than the nearest won
    for (int t = o.first_task; t < o.first_task + o.tasks; ++t) {
      const ShTask sh = sampleShTask(eo, t);
      std::vector<ExpertSegment> experts;
      if (o.chain == "expert") {
        ExpertOptions chain_options = eo;
        chain_options.segments = o.cycles;
        if (o.fresh_kkt_analysis) stride_kkt_ldl_clear_cache();
        experts = solveExpert(model, params, sh, chain_options);
        expert_segments += static_cast<int>(experts.size());
        if (static_cast<int>(experts.size()) < o.cycles) ++expert_tasks_short;
      }
      planner::Task state = initialTask(model, sh);
      for (int k = 0; k < o.cycles; ++k) {
        if (o.chain == "expert" && k >= static_cast<int>(experts.size())) break;
        const ExpertSegment seg = o.chain == "expert" ? experts[static_cast<std::size_t>(k)]
                                                      : segmentTask(sh, state, k * eo.replan_period, eo, params);
        planner::Task task;
        std::unique_ptr<planner::TrajectoryProblem> problem;
        try {
          const auto t0 = std::chrono::steady_clock::now();
          task = lmtr_init->prepare({seg.task, seg.gamma, seg.features});
          if (o.oracle_z || o.diagnose) {
            // Distance (normalized by tau_std) from the decoded tau to the expert's tau of this cycle,
            // with the looked-up z and with the best pair's z.
            const lmtr::LmtrModel& m = lmtr_init->model();
            Eigen::VectorXd expert_tau(m.tau_dim), tau(m.tau_dim);
            lmtr::encodeSegment(seg.result.solution, lmtr_init->frame(), expert_tau);
            const auto dist = [&](const Eigen::VectorXd& decoded) { return (decoded - expert_tau).cwiseQuotient(m.tau_std).norm(); };
            const double looked_up = dist(lmtr_init->tau());
            if (!oracle_decoder) oracle_decoder = std::make_unique<lmtr::LmtrDecoder>(std::make_shared<const lmtr::LmtrModel>(m));
            int best = -1;
            double best_d = std::numeric_limits<double>::infinity();
            for (int p = 0; p < m.numPairs(); ++p) {
              oracle_decoder->decode(m.pairs_z.row(p).transpose(), lmtr_init->x(), tau);
              const double d = dist(tau);
              if (d < best_d) {
                best_d = d;
                best = p;
              }
            }
            oracle_distance.push_back(best_d);
            lookup_distance.push_back(looked_up);
            if (o.diagnose)
              std::fprintf(stderr, "task %d cycle %d: decoded tau vs expert's (normalized): looked-up z %.2f, best pair's z %.2f\n",
                           t, k, looked_up, best_d);
            if (o.oracle_z) task = lmtr_init->prepareWithZ({seg.task, seg.gamma, seg.features}, m.pairs_z.row(best).transpose());
          }
          if (o.candidates > 1) {
            const lmtr::LmtrModel& m = lmtr_init->model();
            const Eigen::VectorXd x = lmtr_init->x();
            const Eigen::VectorXd scale = m.lookup_weights.cwiseSqrt().cwiseQuotient(m.x_std);
            std::vector<std::pair<double, int>> d;
            for (int p = 0; p < m.numPairs(); ++p)
              d.push_back({(m.pairs_x.row(p).transpose() - x).cwiseProduct(scale).squaredNorm(), p});
            const int kc = std::min(o.candidates, m.numPairs());
            std::partial_sort(d.begin(), d.begin() + kc, d.end());
            double best_v = std::numeric_limits<double>::infinity();
            int best_p = d[0].second;
            for (int c = 0; c < kc; ++c) {
              const int pi = d[static_cast<std::size_t>(c)].second;
              const planner::Task tc = lmtr_init->prepareWithZ({seg.task, seg.gamma, seg.features}, m.pairs_z.row(pi).transpose());
              const planner::TrajectoryProblem pc(model, params, tc);
              const auto gc = lmtr_init->guess(pc);
              const double v = o.select == "max" ? pc.maxViolation(gc.data()) : sumViolation(pc, gc);
              if (v < best_v) {
                best_v = v;
                best_p = pi;
              }
            }
            if (best_p != d[0].second) ++candidate_not_nearest;
            task = lmtr_init->prepareWithZ({seg.task, seg.gamma, seg.features}, m.pairs_z.row(best_p).transpose());
          }
          if (o.oracle_blend >= 0.0) {
            Eigen::VectorXd expert_tau(lmtr_init->model().tau_dim);
            lmtr::encodeSegment(seg.result.solution, lmtr_init->frame(), expert_tau);
            const Eigen::VectorXd blended = expert_tau + o.oracle_blend * (lmtr_init->tau() - expert_tau);
            task = lmtr_init->prepareWithTau({seg.task, seg.gamma, seg.features}, blended);
          }
          problem = std::make_unique<planner::TrajectoryProblem>(model, params, task);
          init_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        } catch (const std::invalid_argument& e) {
          ++prepare_failures;
          std::fprintf(stderr, "stride_bench lmtr: task %d cycle %d: %s\n", t, k, e.what());
          break;
        }
        const auto x_lmtr = lmtr_init->guess(*problem);
        const auto x_heur = lmtr::heuristicGuessWithSegmentFootholds(*problem, lmtr_init->tau(), lmtr_init->frame());
        const auto x_naive = init::naiveGuess(*problem);
        if (o.diagnose) {
          // Upper bound: the expert's own converged solution as the guess of its own problem.
          planner::TrajectoryProblem expert_problem(model, params, seg.task);
          planner::SolverOptions long_so = so;
          long_so.max_iterations = 300;
          const auto expert = planner::solve(expert_problem, init::naiveGuess(expert_problem), long_so);
          const auto again = planner::solve(expert_problem, expert.solution.variables(), so);
          std::fprintf(stderr, "task %d cycle %d oracle: expert %d it (converged %d), restarted from its solution: %d it, "
                       "acceptable at %d\n", t, k, expert.stats.iterations, expert.stats.converged ? 1 : 0,
                       again.stats.iterations, iterationsTo(again.stats, o.acceptable_inf_pr));
          std::fprintf(stderr, "task %d cycle %d nearest pair %d at %.3f\n  lmtr:%s\n  heuristic:%s\n  naive:%s\n", t, k,
                       lmtr_init->lookupResult().nearest, lmtr_init->lookupResult().nearest_distance,
                       groupViolations(*problem, x_lmtr).c_str(), groupViolations(*problem, x_heur).c_str(),
                       groupViolations(*problem, x_naive).c_str());
          std::fprintf(stderr, "  lmtr worst: %s\n", problem->describeWorstViolation(x_lmtr.data()).c_str());
        }
        if (o.diagnose) {
          // What the first iterations spend on: each group's violation at the iterate after k
          // iterations (Ipopt's own iterate, not the best one).
          planner::SolverOptions short_so = so;
          short_so.return_best_iterate = false;
          for (const auto& [name, x0] : {std::pair<const char*, const std::vector<double>*>{"lmtr", &x_lmtr},
                                         {"heuristic", &x_heur}})
          {
            std::vector<double> before = *x0;
            for (int its : {1, 2, 4, 8, 16}) {
              short_so.max_iterations = its;
              const auto r = planner::solve(*problem, *x0, short_so);
              const std::vector<double>& now = r.solution.variables();
              // The variables that moved most since the previous report (relative to 1 + |value|).
              std::vector<std::pair<double, int>> moved;
              for (std::size_t j = 0; j < now.size(); ++j)
                moved.push_back({std::abs(now[j] - before[j]) / (1.0 + std::abs(before[j])), static_cast<int>(j)});
              std::partial_sort(moved.begin(), moved.begin() + 4, moved.end(), std::greater<>());
              std::string top;
              for (int m = 0; m < 4; ++m) {
                const auto j = static_cast<std::size_t>(moved[static_cast<std::size_t>(m)].second);
                char buf[96];
                std::snprintf(buf, sizeof buf, " %s %.3g->%.3g", problem->layout()->variableName(static_cast<int>(j)).c_str(),
                              before[j], now[j]);
                top += buf;
              }
              std::fprintf(stderr, "  %s after %d it: cost %.4g%s\n    moved most:%s\n", name, its,
                           problem->cost(now.data()), groupViolations(*problem, now).c_str(), top.c_str());
              before = now;
            }
          }
        }
        planner::PrimalDual oracle;
        const planner::PrimalDual* duals = nullptr;
        if (o.oracle_duals) {
          planner::SolverOptions long_so = so;
          long_so.max_iterations = 300;
          const auto converged = planner::solve(*problem, x_lmtr, long_so);
          oracle = converged.point;
          duals = &oracle;
          if (!o.json_only)
            std::fprintf(stderr, "task %d cycle %d: oracle duals from a %d-iteration solve (converged %d, duals %s)\n", t, k,
                         converged.stats.iterations, converged.stats.converged ? 1 : 0, oracle.lambda.empty() ? "missing" : "kept");
        }
        if (o.fresh_kkt_analysis) stride_kkt_ldl_clear_cache();
        const planner::SolveResult r_lmtr = planner::solve(*problem, x_lmtr, so, nullptr, duals);
        if (o.fresh_kkt_analysis) stride_kkt_ldl_clear_cache();
        const planner::SolveResult r_heur = planner::solve(*problem, x_heur, so, nullptr, duals);
        if (o.print_curves) {
          for (const auto& [name, r] : {std::pair<const char*, const planner::SolveResult*>{"lmtr", &r_lmtr}, {"heuristic", &r_heur}}) {
            std::string line;
            for (const auto& it : r->stats.per_iteration) {
              char buf[64];
              std::snprintf(buf, sizeof buf, " %d:%.2g/%.2g", it.iteration, it.inf_pr, it.max_violation);
              line += buf;
            }
            std::fprintf(stderr, "task %d cycle %d %s inf_pr/violation:%s\n", t, k, name, line.c_str());
          }
        }
        heur.add(r_heur, o.acceptable_inf_pr);
        if (o.fresh_kkt_analysis) stride_kkt_ldl_clear_cache();
        naive.add(planner::solve(*problem, x_naive, so, nullptr, duals), o.acceptable_inf_pr);
        lm.add(r_lmtr, o.acceptable_inf_pr);
        ++cycles_run;
        run_task.push_back(t);
        if (!o.json_only)
          std::fprintf(stderr, "task %d cycle %d: lmtr %d it (acceptable at %d), heuristic %d it (acceptable at %d); "
                       "guess violation lmtr %.3g heuristic %.3g, cost lmtr %.4g heuristic %.4g\n", t,
                       k, r_lmtr.stats.iterations, lm.to_acceptable.back(), heur.iterations.back(),
                       heur.to_acceptable.back(), problem->maxViolation(x_lmtr.data()), problem->maxViolation(x_heur.data()),
                       problem->cost(x_lmtr.data()), problem->cost(x_heur.data()));
        if (o.chain == "expert") continue;
        if (!r_lmtr.stats.converged) break;
        try {
          state = lmtr::shiftedTask(r_lmtr.solution, eo.replan_period, task);
        } catch (const std::invalid_argument&) {
          break;
        }
      }
    }
    const int length = o.max_iterations + 1;
    json fig7{{"name", "lmtr_fig7"},
              {"runs", cycles_run},
              {"kind", lmtr::taskKindName(o.kind)},
              {"tasks", o.tasks},
              {"first_task", o.first_task},
              {"cycles_per_task", o.cycles},
              {"seed", o.seed},
              {"max_iterations", o.max_iterations},
              {"acceptable_inf_pr", o.acceptable_inf_pr},
              {"prepare_failures", prepare_failures},
              {"median_ms", percentile(lm.solve_ms, 0.5)},
              {"p99_ms", percentile(lm.solve_ms, 0.99)},
              {"max_ms", percentile(lm.solve_ms, 1.0)},
              {"lmtr_prepare_ms_median", percentile(init_ms, 0.5)},
              {"lmtr", lm.summary(length, o.acceptable_inf_pr)},
              {"heuristic", heur.summary(length, o.acceptable_inf_pr)},
              {"heuristic_plain", naive.summary(length, o.acceptable_inf_pr)}};
    fig7["measured"] =
        "Paper Fig. 7: per receding-horizon cycle of held-out flat tasks, one 1.2 s problem whose goal is the final "
        "base pose or state LMTR decodes (the mid-motion final state; solver.final_state says which) and whose "
        "contact timing is LMTR's, refined by Ipopt "
        "with the same options from three guesses: 'lmtr' (the decoded segment), 'heuristic' (base linearly "
        "interpolated from the start to that final state, LMTR's contact timing and second-stance footholds) and "
        "'heuristic_plain' (the same without LMTR's footholds). Per iteration: the cost, and two primal "
        "infeasibilities (mean and median over the runs; a run that stopped keeps its last value): "
        "iterations_to_acceptable_violation the unscaled max constraint violation (Ipopt's printed inf_pr; "
        "at_most_half is decided by it), and inf_pr / iterations_to_acceptable the value Ipopt 3.11's "
        "intermediate callback gets, the infeasibility of its internal scaled problem (rows scaled by "
        "gradient-based factors, inequality rows against their slacks). First iteration <= "
        "acceptable_inf_pr (-1: never within max_iterations); ratios are LMTR's over the heuristic's.";
    fig7["chain"] = o.chain;
    fig7["oracle_z"] = o.oracle_z;
    fig7["oracle_blend"] = o.oracle_blend >= 0.0 ? json(o.oracle_blend) : json(nullptr);
    if (!lookup_distance.empty())
      fig7["tau_distance_to_expert_median"] = json{{"looked_up_z", percentile(lookup_distance, 0.5)},
                                                   {"best_pair_z", percentile(oracle_distance, 0.5)}};
    fig7["expert_segments"] = expert_segments;
    fig7["expert_tasks_cut_short"] = expert_tasks_short;
    fig7["training_seeds"] = training_seeds;
    fig7["model"] = model_file;
    fig7["solver"] = json{{"max_iterations", o.max_iterations},
                          {"hessian", o.exact_hessian ? (o.cost_hessian ? "exact, cost only" : "exact") : "limited-memory"},
                          {"warm_start_mu", o.warm_start_mu > 0.0 ? json(o.warm_start_mu) : json(nullptr)},
                          {"force_variable_scale", o.force_scale > 0.0 ? json(o.force_scale) : json(nullptr)},
                          {"hessian_damping", o.hessian_damping},
                          {"oracle_duals", o.oracle_duals},
                          {"lmtr_guess_c2", o.guess.make_base_c2},
                          {"lmtr_guess_force_fit", o.guess.fit_forces},
                          {"lmtr_guess_force_ridge", o.guess.force_ridge},
                          {"lmtr_guess_snap_bound_fraction", o.guess.snap_bound_fraction},
                          {"final_state", o.guess.pin_final_state ? "full: LMTR's decoded final base state (pose, height, roll, pitch, velocity, Euler rates)"
                                                                  : "pose: LMTR's decoded final x, y, yaw"},
                          {"fresh_kkt_analysis", o.fresh_kkt_analysis},
                          {"lmtr_candidates", o.candidates},
                          {"lmtr_candidate_select", o.select}};
    fig7["lmtr_candidate_not_nearest"] = candidate_not_nearest;
    // Paired per-run ratio of iterations to acceptable infeasibility (runs where both got there).
    std::vector<double> ratio;
    for (std::size_t i = 0; i < lm.to_acceptable.size(); ++i)
      if (lm.to_acceptable[i] >= 0 && heur.to_acceptable[i] > 0)
        ratio.push_back(static_cast<double>(lm.to_acceptable[i]) / heur.to_acceptable[i]);
    fig7["iterations_ratio_lmtr_over_heuristic_median"] = percentile(ratio, 0.5);
    {
      const double cl = fig7["lmtr"]["iterations_to_acceptable_censored_mean"];
      const double ch = fig7["heuristic"]["iterations_to_acceptable_censored_mean"];
      fig7["iterations_ratio_of_censored_means"] = ch > 0 ? cl / ch : -1.0;
      const double ml = fig7["lmtr"]["iterations_to_acceptable_median"], mh = fig7["heuristic"]["iterations_to_acceptable_median"];
      fig7["iterations_ratio_of_medians"] = mh > 0 ? ml / mh : -1.0;
      const int cl_mean = fig7["lmtr"]["mean_curve_reaches_acceptable_at"], ch_mean = fig7["heuristic"]["mean_curve_reaches_acceptable_at"];
      const int cl_med = fig7["lmtr"]["median_curve_reaches_acceptable_at"], ch_med = fig7["heuristic"]["median_curve_reaches_acceptable_at"];
      fig7["mean_curve_ratio"] = cl_mean >= 0 && ch_mean > 0 ? static_cast<double>(cl_mean) / ch_mean : -1.0;
      fig7["median_curve_ratio"] = cl_med >= 0 && ch_med > 0 ? static_cast<double>(cl_med) / ch_med : -1.0;
    }
    const double mean_l = fig7["lmtr"]["iterations_to_acceptable_mean"], mean_h = fig7["heuristic"]["iterations_to_acceptable_mean"];
    fig7["iterations_ratio_of_means"] = mean_h > 0 ? mean_l / mean_h : -1.0;
    // Ratio of mean iterations to each threshold (runs that got there), and the solver settings
    // both initializers were refined with.
    json ratio_by = json::object();
    for (const auto& [key, lv] : fig7["lmtr"]["iterations_to_inf_pr"].items()) {
      const double l = lv["mean"], h = fig7["heuristic"]["iterations_to_inf_pr"][key]["mean"];
      const double ls = lv["settled_mean"], hs = fig7["heuristic"]["iterations_to_inf_pr"][key]["settled_mean"];
      ratio_by[key] = json{{"ratio_of_means", h > 0 && l >= 0 ? l / h : -1.0}, {"lmtr_never", lv["never"]},
                           {"heuristic_never", fig7["heuristic"]["iterations_to_inf_pr"][key]["never"]},
                           {"settled_ratio_of_means", hs > 0 && ls >= 0 ? ls / hs : -1.0},
                           {"lmtr_never_settled", lv["never_settled"]},
                           {"heuristic_never_settled", fig7["heuristic"]["iterations_to_inf_pr"][key]["never_settled"]}};
    }
    fig7["ratio_by_threshold"] = ratio_by;
    json ipopt = json::object();
    for (const auto& [name, value] : o.ipopt_options) ipopt[name] = value;
    fig7["ipopt_options"] = ipopt;
    {
      const double vl = fig7["lmtr"]["iterations_to_acceptable_violation"]["censored_mean"];
      const double vh = fig7["heuristic"]["iterations_to_acceptable_violation"]["censored_mean"];
      const double ratio_unscaled = vh > 0 ? vl / vh : -1.0;
      const double ratio_scaled = fig7["iterations_ratio_of_censored_means"];
      fig7["violation_ratio_of_censored_means"] = ratio_unscaled;
      fig7["violation_measured"] =
          "iterations_to_acceptable_violation: the first iteration whose iterate's unscaled max constraint violation "
          "(TrajectoryProblem::maxViolation, the planner's units: the plan an MPC would take; it is the inf_pr "
          "column Ipopt prints) is <= acceptable_inf_pr. Restoration-phase iterations count as not acceptable.";
      // The paper's inf_pr(tau) is the trajectory's primal infeasibility: the unscaled measure.
      fig7["at_most_half"] = ratio_unscaled >= 0.0 && ratio_unscaled <= 0.5;
      fig7["at_most_half_by"] = "violation_ratio_of_censored_means <= 0.5 (unscaled violation, Ipopt's printed inf_pr)";
      fig7["at_most_half_by_scaled_inf_pr"] = ratio_scaled >= 0.0 && ratio_scaled <= 0.5;
      const auto ci = ratioInterval(run_task, lm.to_acceptable_violation, heur.to_acceptable_violation, length);
      const auto ci_scaled = ratioInterval(run_task, lm.to_acceptable, heur.to_acceptable, length);
      fig7["ratio_interval_95"] = json{
          {"measured", "2.5 and 97.5 percentiles of the ratio of censored means over 2000 resamplings of the tasks "
                       "(with replacement, all cycles of a drawn task)"},
          {"unscaled_violation", {ci.first, ci.second}},
          {"scaled_inf_pr", {ci_scaled.first, ci_scaled.second}}};
    }

    json all{{"cases", json::array({decoder, fig7})}};
    if (o.json_only) {
      std::cout << all.dump() << "\n";
    } else {
      std::cout << decoder.dump() << "\n" << fig7.dump() << "\n";
    }
    if (!o.out_json.empty()) std::ofstream(o.out_json) << all.dump(1) << "\n";
    if (!o.png.empty()) {
      const std::string tmp = o.out_json.empty() ? o.png + ".json" : o.out_json;
      if (o.out_json.empty()) std::ofstream(tmp) << all.dump() << "\n";
      const std::string cmd = "/usr/bin/python3 " + std::string(STRIDE_LMTR_PLOT_SCRIPT) + " " + tmp + " " + o.png;
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "stride_bench lmtr: plotting failed: %s\n", cmd.c_str());
        return 1;
      }
      if (o.out_json.empty()) std::remove(tmp.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stride_bench lmtr: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace stride::lmtr_tools
