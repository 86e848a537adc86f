// stride_lmtr_gen: LMTR expert data. Samples stationary-horizon tasks, solves each as a chain of
// expert segments (naive guess, high iteration cap), and writes the converged segments as
// receding-horizon pairs {x, tau} into a sharded dataset (core/lmtr/README.md).
//
//   stride_lmtr_gen --kind flat|terrain --out DIR --tasks N [--seed S] [--segments K]
//                   [--max-iter N] [--speed-min V] [--speed-max V] [--replan-period S] [--gamma-lead S]
//                   [--lateral-max M] [--yaw-max-deg D] [--jobs J | --shard i --of N | --finalize --of N] [--quiet]

#include <stride/lmtr_tools/expert.hpp>
#include <stride/lmtr_tools/shard_pool.hpp>
#include <stride/planner/robot_model.hpp>
#include <stride/robot/robot_description.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

using namespace stride;

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  lmtr_tools::ShardOptions shard;
  lmtr_tools::ExpertOptions o;
  std::vector<std::string> tool_args;
  try {
    shard = lmtr_tools::parseShardOptions(&args);
    for (std::size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      if (i + 1 >= args.size()) throw std::invalid_argument("unknown option or missing value: '" + a + "'");
      const std::string v = args[++i];
      if (a == "--kind") o.kind = lmtr::parseTaskKind(v);
      else if (a == "--seed") o.seed = std::stoull(v);
      else if (a == "--segments") o.segments = std::stoi(v);
      else if (a == "--max-iter") o.max_iterations = std::stoi(v);
      else if (a == "--speed-min") o.speed_min = std::stod(v);
      else if (a == "--speed-max") o.speed_max = std::stod(v);
      else if (a == "--replan-period") o.replan_period = std::stod(v);
      else if (a == "--gamma-lead") o.gamma_lead = std::stod(v);
      else if (a == "--lateral-max") o.lateral_max = std::stod(v);
      else if (a == "--yaw-max-deg") o.yaw_max_deg = std::stod(v);
      else if (a == "--hessian") {
        if (v != "exact" && v != "limited-memory") throw std::invalid_argument("--hessian must be 'exact' or 'limited-memory'");
        o.exact_hessian = v == "exact";
      }
      else throw std::invalid_argument("unknown option '" + a + "'");
      tool_args.push_back(a);
      tool_args.push_back(v);
    }
    if (o.segments < 1 || o.max_iterations < 1) throw std::invalid_argument("--segments and --max-iter must be >= 1");
    if (!(o.speed_min > 0.0 && o.speed_max >= o.speed_min)) throw std::invalid_argument("need 0 < --speed-min <= --speed-max");
    if (!(o.replan_period > 0.0 && o.replan_period < lmtr::kSegmentHorizon))
      throw std::invalid_argument("--replan-period must be in (0, 1.2) s");
    if (!(o.gamma_lead >= lmtr::kSegmentHorizon)) throw std::invalid_argument("--gamma-lead must be >= 1.2 s");
    if (!(o.lateral_max >= 0.0 && o.yaw_max_deg >= 0.0)) throw std::invalid_argument("--lateral-max and --yaw-max-deg must be >= 0");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stride_lmtr_gen: %s\nusage: stride_lmtr_gen --kind flat|terrain --out DIR --tasks N "
                         "[--seed S] [--segments K] [--max-iter N] [--speed-min V] [--speed-max V] [--replan-period S]\n"
                         "       [--gamma-lead S] [--lateral-max M] [--yaw-max-deg D] [--hessian exact|limited-memory]\n"
                         "       [--jobs J | --shard i --of N | --finalize --of N]\n",
                 e.what());
    return 2;
  }
  const planner::PlannerModel model =
      planner::makePlannerModel(robot::RobotDescription::fromUrdfFile(robot::RobotDescription::defaultUrdfPath()));
  const planner::PlannerParams params;
  lmtr::DatasetSpec spec;
  spec.kind = lmtr::taskKindName(o.kind);
  spec.meta_fields = lmtr_tools::expertMetaFields();
  spec.x_fields = lmtr::xFieldNames(o.kind);
  spec.tau_fields = lmtr::tauFieldNames();
  // The planner settings that shape the problem go into the fingerprint too: experts solved under
  // another formulation are another dataset.
  char gen[768];
  std::snprintf(gen, sizeof(gen),
                "{\"tool\":\"stride_lmtr_gen\",\"kind\":\"%s\",\"seed\":%llu,\"tasks\":%lld,\"segments\":%d,"
                "\"replan_period\":%g,\"gamma_lead\":%g,\"max_iterations\":%d,\"lateral_max\":%g,\"yaw_max_deg\":%g,"
                "\"speed\":[%g,%g],\"hessian\":\"%s\",\"horizon\":%g,\"planner\":{\"dt_base_poly\":%g,\"dt_dynamics\":%g,"
                "\"dt_range_of_motion\":%g,\"duration_window\":%g,\"force_polys_per_stance\":%d}}",
                spec.kind.c_str(), static_cast<unsigned long long>(o.seed), static_cast<long long>(shard.num_tasks),
                o.segments, o.replan_period, o.gamma_lead, o.max_iterations, o.lateral_max, o.yaw_max_deg, o.speed_min,
                o.speed_max, o.exact_hessian ? "exact" : "limited-memory", lmtr::kSegmentHorizon, params.dt_base_poly, params.dt_dynamics, params.dt_range_of_motion,
                params.duration_window, params.force_polys_per_stance);
  spec.generator_json = gen;
  const auto task = [&](std::int64_t index, std::vector<double>* records) {
    const lmtr_tools::ShTask sh = lmtr_tools::sampleShTask(o, index);
    const auto segments = lmtr_tools::solveExpert(model, params, sh, o);
    lmtr_tools::appendRecords(sh, segments, o.kind, records);
    return !segments.empty();
  };
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  return lmtr_tools::runSharded("stride_lmtr_gen", self, tool_args, shard, spec, task);
}
