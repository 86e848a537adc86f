// stride_lmtr_synth: writes the synthetic multimodal dataset of synthetic_task.hpp through the
// same sharded, resumable writer as the expert generator (for tests of the CVAE pipeline).
//   stride_lmtr_synth --out DIR --tasks N [--seed S] [--jobs J | --shard i --of N | --finalize --of N]

#include <stride/lmtr_tools/shard_pool.hpp>
#include <stride/lmtr_tools/synthetic_task.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

using namespace stride;
namespace syn = stride::lmtr_tools::synthetic;

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  lmtr_tools::ShardOptions options;
  std::uint64_t seed = 1;
  try {
    options = lmtr_tools::parseShardOptions(&args);
    std::vector<std::string> rest;
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i] == "--seed" && i + 1 < args.size()) seed = std::stoull(args[++i]);
      else throw std::invalid_argument("unknown option '" + args[i] + "'");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stride_lmtr_synth: %s\nusage: stride_lmtr_synth --out DIR --tasks N [--seed S] "
                         "[--jobs J | --shard i --of N | --finalize --of N]\n", e.what());
    return 2;
  }
  lmtr::DatasetSpec spec;
  spec.kind = "synthetic";
  spec.meta_fields = {"task_id", "mode"};
  for (int i = 0; i < syn::kXDim; ++i) spec.x_fields.push_back("x" + std::to_string(i));
  for (int j = 0; j < syn::kTauDim; ++j) spec.tau_fields.push_back("tau" + std::to_string(j));
  spec.generator_json = "{\"tool\":\"stride_lmtr_synth\",\"seed\":" + std::to_string(seed) +
                        ",\"tasks\":" + std::to_string(options.num_tasks) + "}";
  const auto task = [seed](std::int64_t index, std::vector<double>* records) {
    for (const syn::Record& r : syn::makeTask(seed, index)) {
      records->push_back(static_cast<double>(index));
      records->push_back(r.mode);
      records->insert(records->end(), r.x.begin(), r.x.end());
      records->insert(records->end(), r.tau.begin(), r.tau.end());
    }
    return true;
  };
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::vector<std::string> tool_args{"--seed", std::to_string(seed)};
  return lmtr_tools::runSharded("stride_lmtr_synth", self, tool_args, options, spec, task);
}
