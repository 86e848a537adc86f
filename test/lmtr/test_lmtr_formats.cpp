// Dataset and model file formats: round trips, resume after interruption, and the errors a bad
// file must give. Decoder and look-up against direct computations.

#include <stride/lmtr/crc32.hpp>
#include <stride/lmtr/dataset.hpp>
#include <stride/lmtr/decoder.hpp>
#include <stride/lmtr/model.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

namespace fs = std::filesystem;
using namespace stride::lmtr;

namespace {

std::string freshDir(const std::string& name) {
  const fs::path p = fs::path(STRIDE_BINARY_DIR) / "test_tmp" / "lmtr_formats" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

DatasetSpec smallSpec() {
  DatasetSpec s;
  s.kind = "unit";
  s.meta_fields = {"task_id", "t0"};
  s.x_fields = {"a", "b", "c"};
  s.tau_fields = {"t0_", "t1_", "t2_", "t3_"};
  s.generator_json = R"({"seed": 3})";
  return s;
}

// Deterministic records of a task: 0..2 records, values from the task index.
std::vector<double> taskRecords(int task, const DatasetSpec& s) {
  std::vector<double> r;
  for (int k = 0; k < task % 3; ++k) {
    r.push_back(task);
    r.push_back(0.1 * k);
    for (int j = 0; j < s.xDim() + s.tauDim(); ++j) r.push_back(std::sin(task * 7.0 + k * 3.0 + j));
  }
  return r;
}

void writeShard(const std::string& dir, const DatasetSpec& s, int index, int of, int begin, int end) {
  ShardWriter w(dir, s, index, of);
  for (int t = begin + static_cast<int>(w.tasksDone()); t < end; ++t) {
    const auto r = taskRecords(t, s);
    w.addTask(r.data(), static_cast<std::int64_t>(r.size()) / s.recordDim(), true);
  }
  w.finish();
}

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void writeAll(const std::string& path, const std::string& data) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(data.data(), static_cast<std::streamsize>(data.size()));
}

template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LmtrCrc32, MatchesZlibCheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
}

TEST(LmtrDataset, RoundTripAcrossShards) {
  const std::string dir = freshDir("roundtrip");
  const DatasetSpec s = smallSpec();
  writeShard(dir, s, 0, 2, 0, 5);
  EXPECT_THROW(writeManifest(dir, 2), DatasetError);  // shard 1 missing
  writeShard(dir, s, 1, 2, 5, 9);
  writeManifest(dir, 2);
  const Dataset d = readDataset(dir);
  std::vector<double> expect;
  for (int t = 0; t < 9; ++t) {
    const auto r = taskRecords(t, s);
    expect.insert(expect.end(), r.begin(), r.end());
  }
  ASSERT_EQ(d.records() * s.recordDim(), static_cast<std::int64_t>(expect.size()));
  for (std::int64_t i = 0; i < d.records(); ++i) {
    const double* e = expect.data() + i * s.recordDim();
    EXPECT_EQ(d.meta(i, 0), e[0]);
    EXPECT_EQ(d.meta(i, 1), e[1]);
    for (int j = 0; j < s.xDim(); ++j) EXPECT_EQ(d.x(i, j), e[2 + j]);
    for (int j = 0; j < s.tauDim(); ++j) EXPECT_EQ(d.tau(i, j), e[2 + s.xDim() + j]);
  }
  EXPECT_EQ(d.spec.x_fields, s.x_fields);
  EXPECT_EQ(d.spec.kind, "unit");
  EXPECT_EQ(d.shards.size(), 2u);
}

TEST(LmtrDataset, ResumeAfterInterruptionGivesTheSameBytes) {
  const DatasetSpec s = smallSpec();
  const std::string clean = freshDir("clean"), resumed = freshDir("resumed");
  writeShard(clean, s, 0, 1, 0, 10);
  {
    ShardWriter w(resumed, s, 0, 1);
    for (int t = 0; t < 4; ++t) {
      const auto r = taskRecords(t, s);
      w.addTask(r.data(), static_cast<std::int64_t>(r.size()) / s.recordDim(), true);
    }
  }  // "killed" here; plus half a task's bytes appended after the last commit:
  {
    std::ofstream(fs::path(resumed) / (shardBaseName(0, 1) + ".partial"), std::ios::binary | std::ios::app)
        .write("garbage!garbage!", 16);
  }
  {
    ShardWriter w(resumed, s, 0, 1);
    EXPECT_FALSE(w.complete());
    EXPECT_EQ(w.tasksDone(), 4);
    const ShardProgress p = readShardProgress(resumed, 0, 1);
    EXPECT_EQ(p.tasks_done, 4);
    EXPECT_FALSE(p.complete);
  }
  writeShard(resumed, s, 0, 1, 0, 10);
  EXPECT_EQ(readAll(clean + "/" + shardBaseName(0, 1) + ".bin"), readAll(resumed + "/" + shardBaseName(0, 1) + ".bin"));
  EXPECT_FALSE(fs::exists(fs::path(resumed) / (shardBaseName(0, 1) + ".partial")));
  ShardWriter again(resumed, s, 0, 1);
  EXPECT_TRUE(again.complete());
  EXPECT_THROW(again.addTask(nullptr, 0, true), DatasetError);
}

TEST(LmtrDataset, AnotherSpecInTheWayIsAnError) {
  const std::string dir = freshDir("spec");
  writeShard(dir, smallSpec(), 0, 1, 0, 3);
  DatasetSpec other = smallSpec();
  other.generator_json = R"({"seed": 4})";
  EXPECT_NE(errorOf([&] { ShardWriter w(dir, other, 0, 1); }).find("another dataset spec"), std::string::npos);
}

TEST(LmtrDataset, BadSpecsAndRecordsAreRejected) {
  const std::string dir = freshDir("bad");
  DatasetSpec dup = smallSpec();
  dup.tau_fields[0] = "a";
  EXPECT_NE(errorOf([&] { ShardWriter w(dir, dup, 0, 1); }).find("duplicate field name 'a'"), std::string::npos);
  EXPECT_THROW(ShardWriter(dir, smallSpec(), 2, 2), DatasetError);
  ShardWriter w(dir, smallSpec(), 0, 1);
  std::vector<double> r(static_cast<std::size_t>(smallSpec().recordDim()), 1.0);
  r[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(errorOf([&] { w.addTask(r.data(), 1, true); }).find("field 'b'"), std::string::npos);
}

TEST(LmtrDataset, CorruptOrMissingFilesAreNamed) {
  const std::string dir = freshDir("corrupt");
  EXPECT_NE(errorOf([&] { readDataset(dir); }).find("manifest.json is missing"), std::string::npos);
  writeShard(dir, smallSpec(), 0, 1, 0, 6);
  writeManifest(dir, 1);
  const std::string bin = dir + "/" + shardBaseName(0, 1) + ".bin";
  std::string data = readAll(bin);
  data[kShardHeaderBytes + 5] ^= 0x10;
  writeAll(bin, data);
  EXPECT_NE(errorOf([&] { readDataset(dir); }).find("checksum mismatch"), std::string::npos);
  writeAll(bin, data.substr(0, data.size() - 8));
  EXPECT_NE(errorOf([&] { readDataset(dir); }).find("bytes, the manifest says"), std::string::npos);
  std::string manifest = readAll(dir + "/manifest.json");
  const auto pos = manifest.find("\"version\": 1");
  ASSERT_NE(pos, std::string::npos);
  manifest.replace(pos, 12, "\"version\": 7");
  writeAll(dir + "/manifest.json", manifest);
  EXPECT_NE(errorOf([&] { readDataset(dir); }).find("version 7"), std::string::npos);
}

namespace {

// A small model with every activation, random weights, and a look-up table.
LmtrModel randomModel(int x_dim, int z_dim, int tau_dim, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 0.5);
  LmtrModel m;
  m.metadata_json = R"({"kind": "unit"})";
  m.x_dim = x_dim;
  m.z_dim = z_dim;
  m.tau_dim = tau_dim;
  const std::vector<int> sizes{z_dim + x_dim, 9, 7, 8, tau_dim};
  const Activation acts[] = {Activation::kElu, Activation::kTanh, Activation::kRelu, Activation::kIdentity};
  for (std::size_t l = 0; l + 1 < sizes.size(); ++l) {
    DenseLayer layer;
    layer.activation = acts[l];
    layer.weight = RowMatrixXd::NullaryExpr(sizes[l + 1], sizes[l], [&] { return n(rng); });
    layer.bias = Eigen::VectorXd::NullaryExpr(sizes[l + 1], [&] { return n(rng); });
    m.decoder.push_back(layer);
  }
  m.x_mean = Eigen::VectorXd::NullaryExpr(x_dim, [&] { return n(rng); });
  m.x_std = Eigen::VectorXd::NullaryExpr(x_dim, [&] { return 0.5 + std::abs(n(rng)); });
  m.tau_mean = Eigen::VectorXd::NullaryExpr(tau_dim, [&] { return n(rng); });
  m.tau_std = Eigen::VectorXd::NullaryExpr(tau_dim, [&] { return 0.5 + std::abs(n(rng)); });
  m.lookup_weights = Eigen::VectorXd::Ones(x_dim);
  m.pairs_x = RowMatrixXd::NullaryExpr(50, x_dim, [&] { return n(rng); });
  m.pairs_z = RowMatrixXd::NullaryExpr(50, z_dim, [&] { return n(rng); });
  return m;
}

Eigen::VectorXd directForward(const LmtrModel& m, const Eigen::VectorXd& z, const Eigen::VectorXd& x) {
  Eigen::VectorXd u(m.z_dim + m.x_dim);
  u << z, (x - m.x_mean).cwiseQuotient(m.x_std);
  for (const DenseLayer& l : m.decoder) {
    Eigen::VectorXd y = l.weight * u + l.bias;
    for (Eigen::Index i = 0; i < y.size(); ++i) {
      if (l.activation == Activation::kRelu) y[i] = std::max(0.0, y[i]);
      if (l.activation == Activation::kTanh) y[i] = std::tanh(y[i]);
      if (l.activation == Activation::kElu) y[i] = y[i] > 0 ? y[i] : std::exp(y[i]) - 1.0;
    }
    u = y;
  }
  return m.tau_mean + u.cwiseProduct(m.tau_std);
}

// Rewrites the CRC of a model file image after a deliberate edit (so only the edit is detected).
void fixCrc(std::string* data) {
  const std::uint32_t c = crc32(data->data(), data->size() - 4);
  std::memcpy(data->data() + data->size() - 4, &c, 4);
}

}  // namespace

TEST(LmtrModelFile, RoundTripAndDecoderMatchesDirectForwardPass) {
  const std::string dir = freshDir("model");
  const LmtrModel m = randomModel(5, 3, 6, 11);
  m.save(dir + "/m.lmtr");
  auto loaded = std::make_shared<const LmtrModel>(LmtrModel::load(dir + "/m.lmtr"));
  EXPECT_EQ(loaded->kind(), "unit");
  ASSERT_EQ(loaded->decoder.size(), 4u);
  EXPECT_EQ(loaded->decoder[1].weight, m.decoder[1].weight);
  EXPECT_EQ(loaded->pairs_z, m.pairs_z);
  LmtrDecoder decoder(loaded);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd z = Eigen::VectorXd::NullaryExpr(3, [&] { return n(rng); });
    const Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(5, [&] { return n(rng); });
    Eigen::VectorXd tau(6);
    decoder.decode(z, x, tau);
    EXPECT_LT((tau - directForward(m, z, x)).cwiseAbs().maxCoeff(), 1e-12);
  }
  Eigen::VectorXd tau(6), wrong(4);
  EXPECT_THROW(decoder.decode(Eigen::VectorXd::Zero(3), wrong, tau), std::invalid_argument);
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(5);
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(decoder.decode(Eigen::VectorXd::Zero(3), bad, tau), std::invalid_argument);
  EXPECT_NE(errorOf([&] { loaded->requireDims(27, 312); }).find("x in R^5"), std::string::npos);
}

TEST(LmtrModelFile, BadFilesGiveClearErrors) {
  const std::string dir = freshDir("badmodel");
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/none.lmtr"); }).find("cannot be opened"), std::string::npos);
  const LmtrModel m = randomModel(4, 2, 3, 2);
  m.save(dir + "/m.lmtr");
  const std::string good = readAll(dir + "/m.lmtr");

  std::string bad = good;
  bad[0] = 'X';
  writeAll(dir + "/b.lmtr", bad);
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).find("bad magic"), std::string::npos);

  bad = good;
  bad[8] = 2;  // version 2
  writeAll(dir + "/b.lmtr", bad);
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).find("format version 2"), std::string::npos);

  writeAll(dir + "/b.lmtr", good.substr(0, good.size() / 2));
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).find("truncated"), std::string::npos);

  bad = good;
  bad[good.size() / 2] ^= 0x01;
  writeAll(dir + "/b.lmtr", bad);
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).find("checksum mismatch"), std::string::npos);

  // A NaN weight with a valid CRC: the first weight of layer 0 follows the header fields.
  const std::size_t meta_len = m.metadata_json.size();
  const std::size_t first_weight = 8 + 4 + 4 + meta_len + 16 + 12;
  bad = good;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(bad.data() + first_weight, &nan, 8);
  fixCrc(&bad);
  writeAll(dir + "/b.lmtr", bad);
  EXPECT_NE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).find("NaN or inf in decoder layer 0 weights"),
            std::string::npos);

  // Layer 0's input size edited to 7 (z + x = 6): the sizes no longer add up.
  bad = good;
  const std::uint32_t seven = 7;
  std::memcpy(bad.data() + 8 + 4 + 4 + meta_len + 16, &seven, 4);
  fixCrc(&bad);
  writeAll(dir + "/b.lmtr", bad);
  EXPECT_FALSE(errorOf([&] { LmtrModel::load(dir + "/b.lmtr"); }).empty());

  LmtrModel chained = m;
  chained.decoder[1].weight.resize(7, 5);
  chained.decoder[1].weight.setZero();
  EXPECT_NE(errorOf([&] { chained.validate(); }).find("decoder layer 1 takes 5 inputs, expected 9"), std::string::npos);
  LmtrModel zero_std = m;
  zero_std.tau_std[1] = 0.0;
  EXPECT_NE(errorOf([&] { zero_std.save(dir + "/c.lmtr"); }).find("tau std has an entry <= 0"), std::string::npos);
}

TEST(LmtrLatentLookup, NearestAndInverseDistanceWeighted) {
  LmtrModel m = randomModel(4, 2, 3, 9);
  m.lookup_weights << 1.0, 4.0, 0.0, 1.0;
  auto shared = std::make_shared<const LmtrModel>(m);
  LatentLookup lookup(shared);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto dist = [&](const Eigen::VectorXd& x, int i) {
    return std::sqrt(((x - m.pairs_x.row(i).transpose()).cwiseQuotient(m.x_std).array().square() *
                      m.lookup_weights.array()).sum());
  };
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(4, [&] { return n(rng); });
    int best = 0;
    for (int i = 1; i < m.numPairs(); ++i)
      if (dist(x, i) < dist(x, best)) best = i;
    Eigen::VectorXd z(2);
    const auto r = lookup.lookup(x, z);
    EXPECT_EQ(r.nearest, best);
    EXPECT_NEAR(r.nearest_distance, dist(x, best), 1e-12);
    EXPECT_EQ(z, m.pairs_z.row(best).transpose());
  }
  // On a stored x the look-up returns that pair's z exactly.
  Eigen::VectorXd z(2);
  lookup.lookup(m.pairs_x.row(17).transpose(), z);
  EXPECT_EQ(z, m.pairs_z.row(17).transpose());

  m.lookup_k = 3;
  LatentLookup idw(std::make_shared<const LmtrModel>(m));
  const Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(4, [&] { return n(rng); });
  std::vector<int> order(static_cast<std::size_t>(m.numPairs()));
  for (int i = 0; i < m.numPairs(); ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return dist(x, a) < dist(x, b); });
  Eigen::VectorXd expect = Eigen::VectorXd::Zero(2);
  double wsum = 0.0;
  for (int j = 0; j < 3; ++j) {
    const double w = 1.0 / dist(x, order[static_cast<std::size_t>(j)]);
    expect += w * m.pairs_z.row(order[static_cast<std::size_t>(j)]).transpose();
    wsum += w;
  }
  const auto r = idw.lookup(x, z);
  EXPECT_EQ(r.neighbours, 3);
  EXPECT_LT((z - expect / wsum).cwiseAbs().maxCoeff(), 1e-12);
}
