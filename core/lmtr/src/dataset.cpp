#include <stride/lmtr/crc32.hpp>
#include <stride/lmtr/dataset.hpp>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

namespace stride::lmtr {
namespace fs = std::filesystem;
using nlohmann::json;

static_assert(sizeof(double) == 8, "float64 records");
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the LMTR dataset and model formats are little-endian; add byte swapping for this host"
#endif

namespace {

constexpr char kShardMagic[8] = {'S', 'T', 'R', 'L', 'M', 'T', 'R', 'D'};

std::string pathIn(const std::string& dir, const std::string& name) { return (fs::path(dir) / name).string(); }

json specJson(const DatasetSpec& s) {
  return json{{"kind", s.kind}, {"meta_fields", s.meta_fields}, {"x_fields", s.x_fields}, {"tau_fields", s.tau_fields}};
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetError("cannot open '" + path + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json readJson(const std::string& path) {
  try {
    return json::parse(readText(path));
  } catch (const json::exception& e) {
    throw DatasetError("'" + path + "' is not valid JSON: " + e.what());
  }
}

// Write to a temporary file in the same folder, then rename: readers never see half a file.
void writeAtomically(const std::string& path, const void* data, std::size_t size) {
  // Unique per writer (shards may finish at the same moment in different processes).
  static const std::string suffix = ".tmp" + std::to_string(reinterpret_cast<std::uintptr_t>(&suffix) ^
                                                            static_cast<std::uintptr_t>(std::random_device{}()));
  const std::string tmp = path + suffix;
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw DatasetError("cannot write '" + tmp + "': " + std::strerror(errno));
  const bool ok = std::fwrite(data, 1, size, f) == size && std::fflush(f) == 0;
  std::fclose(f);
  if (!ok) throw DatasetError("short write to '" + tmp + "'");
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw DatasetError("cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

void writeJsonAtomically(const std::string& path, const json& j) {
  const std::string text = j.dump(1) + "\n";
  writeAtomically(path, text.data(), text.size());
}

std::string hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%08x", v);
  return buf;
}

std::uint32_t parseHex32(const std::string& s, const std::string& where) {
  try {
    std::size_t used = 0;
    const unsigned long v = std::stoul(s, &used, 16);
    if (used != s.size() || v > 0xFFFFFFFFul) throw std::invalid_argument(s);
    return static_cast<std::uint32_t>(v);
  } catch (const std::exception&) {
    throw DatasetError(where + ": bad crc32 '" + s + "'");
  }
}

template <typename T>
void put(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
T get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

std::string shardHeader(const DatasetSpec& spec, std::int64_t records, int index, int num_shards) {
  std::string h(kShardMagic, 8);
  put<std::uint32_t>(&h, kDatasetVersion);
  put<std::uint32_t>(&h, static_cast<std::uint32_t>(spec.metaDim()));
  put<std::uint32_t>(&h, static_cast<std::uint32_t>(spec.xDim()));
  put<std::uint32_t>(&h, static_cast<std::uint32_t>(spec.tauDim()));
  put<std::uint64_t>(&h, static_cast<std::uint64_t>(records));
  put<std::uint32_t>(&h, static_cast<std::uint32_t>(index));
  put<std::uint32_t>(&h, static_cast<std::uint32_t>(num_shards));
  return h;
}

DatasetSpec specFromJson(const json& j, const std::string& where) {
  DatasetSpec s;
  try {
    s.kind = j.at("kind").get<std::string>();
    s.meta_fields = j.at("meta_fields").get<std::vector<std::string>>();
    s.x_fields = j.at("x_fields").get<std::vector<std::string>>();
    s.tau_fields = j.at("tau_fields").get<std::vector<std::string>>();
    if (j.contains("generator")) s.generator_json = j.at("generator").dump();
  } catch (const json::exception& e) {
    throw DatasetError(where + ": " + e.what());
  }
  return s;
}

ShardInfo shardInfoFromJson(const json& j, const std::string& where) {
  ShardInfo s;
  try {
    s.index = j.at("index").get<int>();
    s.num_shards = j.at("of").get<int>();
    s.file = j.at("file").get<std::string>();
    s.records = j.at("records").get<std::int64_t>();
    s.tasks_attempted = j.at("tasks_attempted").get<std::int64_t>();
    s.tasks_kept = j.at("tasks_kept").get<std::int64_t>();
    s.bytes = j.at("bytes").get<std::uint64_t>();
    s.crc32 = parseHex32(j.at("crc32").get<std::string>(), where);
  } catch (const json::exception& e) {
    throw DatasetError(where + ": " + e.what());
  }
  return s;
}

json shardInfoJson(const ShardInfo& s) {
  return json{{"index", s.index},       {"of", s.num_shards},           {"file", s.file},
              {"records", s.records},   {"tasks_attempted", s.tasks_attempted},
              {"tasks_kept", s.tasks_kept}, {"bytes", s.bytes},        {"crc32", hex32(s.crc32)}};
}

void checkShardArgs(int index, int num_shards) {
  if (num_shards < 1 || num_shards > 99999 || index < 0 || index >= num_shards)
    throw DatasetError("shard " + std::to_string(index) + " of " + std::to_string(num_shards) +
                       ": need 0 <= index < of <= 99999");
}

}  // namespace

void DatasetSpec::validate() const {
  if (kind.empty()) throw DatasetError("dataset spec: empty kind");
  if (x_fields.empty()) throw DatasetError("dataset spec: no x fields");
  if (tau_fields.empty()) throw DatasetError("dataset spec: no tau fields");
  std::set<std::string> seen;
  for (const auto* group : {&meta_fields, &x_fields, &tau_fields}) {
    for (const auto& name : *group) {
      if (name.empty()) throw DatasetError("dataset spec: empty field name");
      if (!seen.insert(name).second) throw DatasetError("dataset spec: duplicate field name '" + name + "'");
    }
  }
  json g;
  try {
    g = json::parse(generator_json);
  } catch (const json::exception& e) {
    throw DatasetError(std::string("dataset spec: generator_json is not JSON: ") + e.what());
  }
  if (!g.is_object()) throw DatasetError("dataset spec: generator_json must be a JSON object");
}

std::uint32_t DatasetSpec::fingerprint() const {
  // The generator's parameters count: resuming a shard with other options would mix two datasets.
  json j = specJson(*this);
  j["generator"] = json::parse(generator_json);
  const std::string text = j.dump();
  return crc32(text.data(), text.size());
}

std::string shardBaseName(int index, int num_shards) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "shard-%05d-of-%05d", index, num_shards);
  return buf;
}

ShardWriter::ShardWriter(std::string dir, DatasetSpec spec, int index, int num_shards)
    : dir_(std::move(dir)), spec_(std::move(spec)), index_(index), num_shards_(num_shards) {
  checkShardArgs(index, num_shards);
  spec_.validate();
  base_ = shardBaseName(index, num_shards);
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw DatasetError("cannot create dataset folder '" + dir_ + "': " + ec.message());

  const std::string sidecar = pathIn(dir_, base_ + ".json");
  const std::string progress = pathIn(dir_, base_ + ".progress.json");
  const std::string partial = pathIn(dir_, base_ + ".partial");
  if (fs::exists(sidecar)) {
    const json j = readJson(sidecar);
    if (j.value("spec_fingerprint", std::string()) != hex32(spec_.fingerprint()))
      throw DatasetError("'" + sidecar + "' is a complete shard of another dataset spec; use another folder");
    const ShardInfo info = shardInfoFromJson(j, sidecar);
    complete_ = true;
    tasks_attempted_ = info.tasks_attempted;
    tasks_kept_ = info.tasks_kept;
    records_ = info.records;
    return;
  }
  std::uint64_t committed_bytes = 0;
  if (fs::exists(progress)) {
    const json j = readJson(progress);
    if (j.value("spec_fingerprint", std::string()) != hex32(spec_.fingerprint()))
      throw DatasetError("'" + progress + "' belongs to a partial shard of another dataset spec; use another folder");
    tasks_attempted_ = j.at("tasks_done").get<std::int64_t>();
    tasks_kept_ = j.at("tasks_kept").get<std::int64_t>();
    records_ = j.at("records").get<std::int64_t>();
    committed_bytes = static_cast<std::uint64_t>(records_) * static_cast<std::uint64_t>(spec_.recordDim()) * 8u;
  }
  // Drop whatever a run wrote after its last commit (a task cut short).
  if (fs::exists(partial)) {
    if (fs::file_size(partial) < committed_bytes)
      throw DatasetError("'" + partial + "' is shorter than its progress file says; delete both to restart the shard");
    fs::resize_file(partial, committed_bytes, ec);
    if (ec) throw DatasetError("cannot truncate '" + partial + "': " + ec.message());
  } else if (committed_bytes > 0) {
    throw DatasetError("'" + progress + "' exists but '" + partial + "' does not; delete the progress file");
  }
  partial_ = std::fopen(partial.c_str(), "ab");
  if (!partial_) throw DatasetError("cannot open '" + partial + "': " + std::strerror(errno));
}

ShardWriter::~ShardWriter() {
  if (partial_) std::fclose(partial_);
}

void ShardWriter::commitProgress() {
  const json j{{"index", index_},          {"of", num_shards_},      {"tasks_done", tasks_attempted_},
               {"tasks_kept", tasks_kept_}, {"records", records_},    {"spec_fingerprint", hex32(spec_.fingerprint())}};
  writeJsonAtomically(pathIn(dir_, base_ + ".progress.json"), j);
}

void ShardWriter::addTask(const double* records, std::int64_t num_records, bool kept) {
  if (complete_) throw DatasetError("shard '" + base_ + "' is complete: nothing can be added");
  if (num_records < 0) throw DatasetError("addTask: negative record count");
  const std::size_t n = static_cast<std::size_t>(num_records) * static_cast<std::size_t>(spec_.recordDim());
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(records[i])) {
      const int field = static_cast<int>(i % static_cast<std::size_t>(spec_.recordDim()));
      const int m = spec_.metaDim(), xd = spec_.xDim();
      const std::string& name = field < m        ? spec_.meta_fields[static_cast<std::size_t>(field)]
                                : field < m + xd ? spec_.x_fields[static_cast<std::size_t>(field - m)]
                                                 : spec_.tau_fields[static_cast<std::size_t>(field - m - xd)];
      throw DatasetError("addTask: non-finite value in field '" + name + "' of record " +
                         std::to_string(i / static_cast<std::size_t>(spec_.recordDim())));
    }
  }
  if (n > 0 && (std::fwrite(records, sizeof(double), n, partial_) != n || std::fflush(partial_) != 0))
    throw DatasetError("write to partial shard '" + base_ + "' failed: " + std::strerror(errno));
  ++tasks_attempted_;
  if (kept) ++tasks_kept_;
  records_ += num_records;
  commitProgress();
}

ShardInfo ShardWriter::finish() {
  const std::string sidecar = pathIn(dir_, base_ + ".json");
  if (complete_) return shardInfoFromJson(readJson(sidecar), sidecar);
  std::fclose(partial_);
  partial_ = nullptr;
  const std::string partial = pathIn(dir_, base_ + ".partial");
  std::string data = shardHeader(spec_, records_, index_, num_shards_);
  data += readText(partial);
  const std::uint64_t expect = kShardHeaderBytes + static_cast<std::uint64_t>(records_) * spec_.recordDim() * 8u;
  if (data.size() != expect) throw DatasetError("partial shard '" + partial + "' has the wrong size");
  ShardInfo info;
  info.index = index_;
  info.num_shards = num_shards_;
  info.file = base_ + ".bin";
  info.records = records_;
  info.tasks_attempted = tasks_attempted_;
  info.tasks_kept = tasks_kept_;
  info.bytes = data.size();
  info.crc32 = crc32(data.data(), data.size());
  writeAtomically(pathIn(dir_, info.file), data.data(), data.size());
  json side = shardInfoJson(info);
  side["spec_fingerprint"] = hex32(spec_.fingerprint());
  side["spec"] = specJson(spec_);
  side["spec"]["generator"] = json::parse(spec_.generator_json);
  writeJsonAtomically(sidecar, side);
  std::error_code ec;
  fs::remove(partial, ec);
  fs::remove(pathIn(dir_, base_ + ".progress.json"), ec);
  complete_ = true;
  return info;
}

ShardProgress readShardProgress(const std::string& dir, int index, int num_shards) {
  ShardProgress p;
  const std::string base = shardBaseName(index, num_shards);
  try {
    const std::string sidecar = pathIn(dir, base + ".json");
    if (fs::exists(sidecar)) {
      const ShardInfo info = shardInfoFromJson(readJson(sidecar), sidecar);
      p.complete = true;
      p.tasks_done = info.tasks_attempted;
      p.tasks_kept = info.tasks_kept;
      p.records = info.records;
      return p;
    }
    const std::string progress = pathIn(dir, base + ".progress.json");
    if (fs::exists(progress)) {
      const json j = readJson(progress);
      p.tasks_done = j.value("tasks_done", std::int64_t{0});
      p.tasks_kept = j.value("tasks_kept", std::int64_t{0});
      p.records = j.value("records", std::int64_t{0});
    }
  } catch (const std::exception&) {
    // A display only: a file being replaced right now reads as "no news".
  }
  return p;
}

void writeManifest(const std::string& dir, int num_shards) {
  checkShardArgs(0, num_shards);
  std::vector<std::string> missing;
  json shards = json::array();
  json spec_j;
  std::string fingerprint;
  std::int64_t total = 0, attempted = 0, kept = 0;
  for (int i = 0; i < num_shards; ++i) {
    const std::string sidecar = pathIn(dir, shardBaseName(i, num_shards) + ".json");
    if (!fs::exists(sidecar)) {
      missing.push_back(std::to_string(i));
      continue;
    }
    json j = readJson(sidecar);
    const ShardInfo info = shardInfoFromJson(j, sidecar);
    if (fingerprint.empty()) {
      fingerprint = j.value("spec_fingerprint", std::string());
      spec_j = j.at("spec");
    } else if (j.value("spec_fingerprint", std::string()) != fingerprint) {
      throw DatasetError("'" + sidecar + "' was written with another dataset spec than shard 0's");
    }
    if (!fs::exists(pathIn(dir, info.file)) || fs::file_size(pathIn(dir, info.file)) != info.bytes)
      throw DatasetError("shard file '" + pathIn(dir, info.file) + "' is missing or not " +
                         std::to_string(info.bytes) + " bytes");
    total += info.records;
    attempted += info.tasks_attempted;
    kept += info.tasks_kept;
    shards.push_back(shardInfoJson(info));
  }
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw DatasetError("dataset '" + dir + "': shards not complete yet: " + list + " (of " +
                       std::to_string(num_shards) + ")");
  }
  json m;
  m["format"] = kDatasetFormat;
  m["version"] = kDatasetVersion;
  m["kind"] = spec_j.at("kind");
  m["byte_order"] = "little";
  m["dtype"] = "float64";
  m["header_bytes"] = kShardHeaderBytes;
  m["record_layout"] = json::array({"meta", "x", "tau"});
  m["meta_dim"] = spec_j.at("meta_fields").size();
  m["x_dim"] = spec_j.at("x_fields").size();
  m["tau_dim"] = spec_j.at("tau_fields").size();
  m["meta_fields"] = spec_j.at("meta_fields");
  m["x_fields"] = spec_j.at("x_fields");
  m["tau_fields"] = spec_j.at("tau_fields");
  m["generator"] = spec_j.value("generator", json::object());
  m["spec_fingerprint"] = fingerprint;
  m["records"] = total;
  m["tasks_attempted"] = attempted;
  m["tasks_kept"] = kept;
  m["num_shards"] = num_shards;
  m["shards"] = shards;
  writeJsonAtomically(pathIn(dir, "manifest.json"), m);
}

Dataset readDataset(const std::string& dir, bool verify_checksums) {
  const std::string manifest_path = pathIn(dir, "manifest.json");
  if (!fs::exists(manifest_path))
    throw DatasetError("no dataset at '" + dir + "': manifest.json is missing (generation not finished?)");
  const json m = readJson(manifest_path);
  if (m.value("format", std::string()) != kDatasetFormat)
    throw DatasetError("'" + manifest_path + "' is not a " + kDatasetFormat + " manifest");
  const int version = m.value("version", -1);
  if (version != kDatasetVersion)
    throw DatasetError("'" + manifest_path + "' is dataset format version " + std::to_string(version) +
                       "; this build reads version " + std::to_string(kDatasetVersion));
  Dataset d;
  d.spec = specFromJson(m, manifest_path);
  d.spec.validate();
  for (const char* key : {"meta_dim", "x_dim", "tau_dim"}) {
    const int declared = m.value(key, -1);
    const int actual = std::string(key) == "meta_dim" ? d.spec.metaDim()
                       : std::string(key) == "x_dim"  ? d.spec.xDim()
                                                      : d.spec.tauDim();
    if (declared != actual)
      throw DatasetError("'" + manifest_path + "': " + key + " = " + std::to_string(declared) + " but " +
                         std::to_string(actual) + " field names");
  }
  std::int64_t total = 0;
  for (const auto& sj : m.at("shards")) {
    d.shards.push_back(shardInfoFromJson(sj, manifest_path));
    total += d.shards.back().records;
  }
  const int rd = d.spec.recordDim();
  d.meta.resize(total, d.spec.metaDim());
  d.x.resize(total, d.spec.xDim());
  d.tau.resize(total, d.spec.tauDim());
  std::int64_t row = 0;
  for (const auto& s : d.shards) {
    const std::string path = pathIn(dir, s.file);
    if (!fs::exists(path)) throw DatasetError("shard file '" + path + "' listed in the manifest is missing");
    const std::string data = readText(path);
    if (data.size() != s.bytes)
      throw DatasetError("shard file '" + path + "' is " + std::to_string(data.size()) + " bytes, the manifest says " +
                         std::to_string(s.bytes));
    if (verify_checksums && crc32(data.data(), data.size()) != s.crc32)
      throw DatasetError("shard file '" + path + "': checksum mismatch (corrupt or replaced)");
    if (data.size() < static_cast<std::size_t>(kShardHeaderBytes) || std::memcmp(data.data(), kShardMagic, 8) != 0)
      throw DatasetError("shard file '" + path + "' is not a stride LMTR shard (bad magic)");
    const char* h = data.data() + 8;
    const std::uint32_t v = get<std::uint32_t>(h);
    if (v != static_cast<std::uint32_t>(kDatasetVersion))
      throw DatasetError("shard file '" + path + "' is version " + std::to_string(v));
    if (get<std::uint32_t>(h + 4) != static_cast<std::uint32_t>(d.spec.metaDim()) ||
        get<std::uint32_t>(h + 8) != static_cast<std::uint32_t>(d.spec.xDim()) ||
        get<std::uint32_t>(h + 12) != static_cast<std::uint32_t>(d.spec.tauDim()))
      throw DatasetError("shard file '" + path + "': header dimensions differ from the manifest's");
    const auto records = static_cast<std::int64_t>(get<std::uint64_t>(h + 16));
    if (records != s.records ||
        data.size() != kShardHeaderBytes + static_cast<std::size_t>(records) * static_cast<std::size_t>(rd) * 8u)
      throw DatasetError("shard file '" + path + "': record count or size inconsistent");
    std::vector<double> aligned(static_cast<std::size_t>(records) * static_cast<std::size_t>(rd));
    std::memcpy(aligned.data(), data.data() + kShardHeaderBytes, aligned.size() * sizeof(double));
    for (std::int64_t r = 0; r < records; ++r, ++row) {
      const double* p = aligned.data() + r * rd;
      for (int j = 0; j < d.spec.metaDim(); ++j) d.meta(row, j) = p[j];
      for (int j = 0; j < d.spec.xDim(); ++j) d.x(row, j) = p[d.spec.metaDim() + j];
      for (int j = 0; j < d.spec.tauDim(); ++j) d.tau(row, j) = p[d.spec.metaDim() + d.spec.xDim() + j];
    }
  }
  return d;
}

}  // namespace stride::lmtr
