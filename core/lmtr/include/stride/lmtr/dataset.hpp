#pragma once
// The LMTR expert dataset, format version 1 (documented in core/lmtr/README.md): a folder with
// manifest.json and shard files shard-IIIII-of-NNNNN.bin, each a 40-byte header followed by records
// of little-endian float64, one record = [meta..., x..., tau...]. Written by C++ (ShardWriter,
// writeManifest), read by C++ (readDataset) and Python (tools/lmtr/lmtr_dataset.py).
//
// Generation runs as independent shards (`--shard i --of N`): each shard has its own files, so
// shards may run in separate processes or on separate machines. A shard commits after every task
// (records appended, then a progress file replaced atomically), so an interrupted run resumes
// where it stopped; a complete shard has a .bin and a sidecar .json, and the manifest is
// assembled from the sidecars once all N exist.

#include <Eigen/Core>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace stride::lmtr {

inline constexpr int kDatasetVersion = 1;
inline constexpr const char* kDatasetFormat = "stride-lmtr-dataset";
inline constexpr int kShardHeaderBytes = 40;

class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct DatasetSpec {
  std::string kind;                      // "flat", "terrain", "synthetic", ...
  std::vector<std::string> meta_fields;  // bookkeeping per record, e.g. task_id, t0
  std::vector<std::string> x_fields;     // the condition (task) x
  std::vector<std::string> tau_fields;   // the reconstructed segment tau
  std::string generator_json = "{}";     // a JSON object: how the data was made (free-form)

  int metaDim() const { return static_cast<int>(meta_fields.size()); }
  int xDim() const { return static_cast<int>(x_fields.size()); }
  int tauDim() const { return static_cast<int>(tau_fields.size()); }
  int recordDim() const { return metaDim() + xDim() + tauDim(); }
  // Throws DatasetError naming the problem (empty kind or x/tau, duplicate names, bad JSON).
  void validate() const;
  // CRC-32 of the canonical JSON of kind, field names and generator: equal specs, equal fingerprints.
  std::uint32_t fingerprint() const;
};

struct ShardInfo {
  int index = 0, num_shards = 0;
  std::string file;                  // name inside the dataset folder
  std::int64_t records = 0;
  std::int64_t tasks_attempted = 0;  // tasks processed, kept or not
  std::int64_t tasks_kept = 0;       // tasks whose records were kept (e.g. converged solves)
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;           // of the whole .bin file
};

std::string shardBaseName(int index, int num_shards);  // "shard-00003-of-00008"

class ShardWriter {
 public:
  // Opens shard `index` of `num_shards` in `dir` (created if missing). A complete shard with
  // the same spec: complete() is true. A partial one: resumed, tasksDone() tasks are already in.
  // A shard of another spec in the way: DatasetError.
  ShardWriter(std::string dir, DatasetSpec spec, int index, int num_shards);
  ~ShardWriter();
  ShardWriter(const ShardWriter&) = delete;
  ShardWriter& operator=(const ShardWriter&) = delete;

  bool complete() const { return complete_; }
  std::int64_t tasksDone() const { return tasks_attempted_; }
  std::int64_t recordsWritten() const { return records_; }
  const DatasetSpec& spec() const { return spec_; }

  // Appends the records of one task (num_records x recordDim, row-major; 0 records for a task
  // that was not kept) and commits. Throws on NaN/inf in a record or an I/O error.
  void addTask(const double* records, std::int64_t num_records, bool kept);
  // Writes the .bin and its sidecar, removes the partial files. Idempotent on a complete shard.
  ShardInfo finish();

 private:
  void commitProgress();
  std::string dir_, base_;
  DatasetSpec spec_;
  int index_, num_shards_;
  bool complete_ = false;
  std::int64_t tasks_attempted_ = 0, tasks_kept_ = 0, records_ = 0;
  std::FILE* partial_ = nullptr;
};

// Progress of one shard as seen from outside (for a progress display; never throws on a
// missing shard: nothing done yet).
struct ShardProgress {
  bool complete = false;
  std::int64_t tasks_done = 0, tasks_kept = 0, records = 0;
};
ShardProgress readShardProgress(const std::string& dir, int index, int num_shards);

// Assembles manifest.json from the sidecars of shards 0..num_shards-1 (written atomically).
// Throws DatasetError listing missing shards or shards of another spec.
void writeManifest(const std::string& dir, int num_shards);

struct Dataset {
  DatasetSpec spec;
  std::vector<ShardInfo> shards;
  Eigen::MatrixXd meta, x, tau;  // one row per record, shards in index order
  std::int64_t records() const { return static_cast<std::int64_t>(x.rows()); }
};

// Reads manifest.json and every shard; checks format, version, dimensions, sizes and (unless
// verify_checksums is false) CRCs. Throws DatasetError naming the file and what is wrong.
Dataset readDataset(const std::string& dir, bool verify_checksums = true);

}  // namespace stride::lmtr
