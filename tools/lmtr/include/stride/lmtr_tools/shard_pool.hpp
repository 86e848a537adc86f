#pragma once
// Sharded dataset generation shared by the LMTR generators (stride_lmtr_gen, stride_lmtr_synth).
//
// Tasks 0..T-1 are split into N contiguous shards; shard i is one plain command
// (`--shard i --of N`), so a batch scheduler (Slurm array jobs, Ray, Kubernetes Jobs) runs it
// unchanged and then `--finalize --of N` writes the manifest. Without --shard the tool is its own
// scheduler: a pool of --jobs child processes (this same executable with --shard i --of N), a
// progress display, and the manifest at the end. Re-running any of these after an interruption
// resumes: complete shards are skipped, partial ones continue after their last committed task.

#include <stride/lmtr/dataset.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace stride::lmtr_tools {

struct ShardOptions {
  std::string out_dir;
  std::int64_t num_tasks = 0;
  int shard = -1;         // -1: pool mode
  int num_shards = 0;     // --of
  int jobs = 2;           // pool size
  bool finalize_only = false;
  bool quiet = false;
};

// Reads --out, --tasks, --shard, --of, --jobs, --finalize, --quiet from args and removes them;
// the rest stays for the tool. Throws std::invalid_argument naming a bad option.
ShardOptions parseShardOptions(std::vector<std::string>* args);

// Task range of shard i of n over T tasks: [begin, end).
std::pair<std::int64_t, std::int64_t> shardRange(std::int64_t num_tasks, int index, int num_shards);

// One task -> its records (num x recordDim, row-major, appended to `records`); returns whether
// the task is kept (e.g. the expert solve converged). Must depend only on the task index and the
// tool's options, so a resumed or re-run shard produces the same data.
using TaskFunction = std::function<bool(std::int64_t task_index, std::vector<double>* records)>;

// Runs the whole thing as the options say (one shard, the pool, or finalize). `self` is the
// path of this executable and `tool_args` the tool's own arguments, passed on to the children.
// Returns the process exit code; errors are printed with the tool's name.
int runSharded(const std::string& tool_name, const std::string& self, const std::vector<std::string>& tool_args,
               const ShardOptions& options, const lmtr::DatasetSpec& spec, const TaskFunction& task);

}  // namespace stride::lmtr_tools
