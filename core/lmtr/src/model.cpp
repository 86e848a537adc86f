#include <stride/lmtr/crc32.hpp>
#include <stride/lmtr/model.hpp>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace stride::lmtr {
namespace {

constexpr char kMagic[8] = {'S', 'T', 'R', 'L', 'M', 'T', 'R', 'M'};
constexpr char kEndMagic[8] = {'S', 'T', 'R', 'L', 'M', 'E', 'N', 'D'};
constexpr std::uint32_t kMaxDim = 1u << 16;
constexpr std::uint32_t kMaxPairs = 1u << 24;

// Bounds-checked little-endian reader: a short file is an error naming what was being read.
class Reader {
 public:
  Reader(const std::string& data, std::string where) : data_(data), where_(std::move(where)) {}
  void bytes(void* out, std::size_t n, const char* what) {
    if (n > data_.size() - pos_)
      throw ModelError(where_ + ": truncated at byte " + std::to_string(pos_) + " while reading " + what);
    std::memcpy(out, data_.data() + pos_, n);
    pos_ += n;
  }
  std::uint32_t u32(const char* what) {
    std::uint32_t v;
    bytes(&v, 4, what);
    return v;
  }
  std::uint32_t dim(const char* what, std::uint32_t max) {
    const std::uint32_t v = u32(what);
    if (v == 0 || v > max) throw ModelError(where_ + ": " + what + " = " + std::to_string(v) + " is out of range");
    return v;
  }
  template <typename Derived>
  void f64(Eigen::PlainObjectBase<Derived>* m, const char* what) {
    bytes(m->data(), static_cast<std::size_t>(m->size()) * 8u, what);
  }
  std::size_t pos() const { return pos_; }

 private:
  const std::string& data_;
  std::string where_;
  std::size_t pos_ = 0;
};

template <typename T>
void put(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename Derived>
void putMatrix(std::string* out, const Eigen::PlainObjectBase<Derived>& m) {
  out->append(reinterpret_cast<const char*>(m.data()), static_cast<std::size_t>(m.size()) * 8u);
}

template <typename Derived>
void requireFinite(const Eigen::MatrixBase<Derived>& m, const std::string& where, const std::string& what) {
  if (!m.allFinite()) throw ModelError(where + ": NaN or inf in " + what);
}

}  // namespace

const char* activationName(Activation a) {
  switch (a) {
    case Activation::kIdentity: return "identity";
    case Activation::kRelu: return "relu";
    case Activation::kTanh: return "tanh";
    case Activation::kElu: return "elu";
  }
  return "unknown";
}

std::string LmtrModel::kind() const {
  try {
    const auto j = nlohmann::json::parse(metadata_json);
    return j.value("kind", std::string());
  } catch (const std::exception&) {
    return {};
  }
}

void LmtrModel::validate(const std::string& where) const {
  if (x_dim <= 0 || tau_dim <= 0 || z_dim <= 0)
    throw ModelError(where + ": dimensions must be positive (x " + std::to_string(x_dim) + ", tau " +
                     std::to_string(tau_dim) + ", z " + std::to_string(z_dim) + ")");
  try {
    if (!nlohmann::json::parse(metadata_json).is_object()) throw ModelError(where + ": metadata is not a JSON object");
  } catch (const nlohmann::json::exception& e) {
    throw ModelError(where + ": metadata is not JSON: " + e.what());
  }
  if (decoder.empty()) throw ModelError(where + ": the decoder has no layers");
  int in = z_dim + x_dim;
  for (std::size_t l = 0; l < decoder.size(); ++l) {
    const DenseLayer& layer = decoder[l];
    const std::string name = "decoder layer " + std::to_string(l);
    if (layer.in() != in)
      throw ModelError(where + ": " + name + " takes " + std::to_string(layer.in()) + " inputs, expected " +
                       std::to_string(in) + (l == 0 ? " (z_dim + x_dim)" : " (previous layer's outputs)"));
    if (layer.bias.size() != layer.out())
      throw ModelError(where + ": " + name + " has " + std::to_string(layer.bias.size()) + " biases for " +
                       std::to_string(layer.out()) + " outputs");
    if (static_cast<std::uint32_t>(layer.activation) > static_cast<std::uint32_t>(Activation::kElu))
      throw ModelError(where + ": " + name + " has unknown activation code " +
                       std::to_string(static_cast<std::uint32_t>(layer.activation)));
    requireFinite(layer.weight, where, name + " weights");
    requireFinite(layer.bias, where, name + " biases");
    in = layer.out();
  }
  if (in != tau_dim)
    throw ModelError(where + ": the decoder outputs " + std::to_string(in) + " values, tau_dim is " +
                     std::to_string(tau_dim));
  if (decoder.back().activation != Activation::kIdentity)
    throw ModelError(where + ": the decoder's last layer must be linear (normalized tau is unbounded)");
  const auto checkStats = [&](const Eigen::VectorXd& mean, const Eigen::VectorXd& stdev, int n, const char* what) {
    if (mean.size() != n || stdev.size() != n)
      throw ModelError(where + ": " + what + " normalization has " + std::to_string(mean.size()) + "/" +
                       std::to_string(stdev.size()) + " entries, expected " + std::to_string(n));
    requireFinite(mean, where, std::string(what) + " mean");
    requireFinite(stdev, where, std::string(what) + " std");
    if ((stdev.array() <= 0.0).any()) throw ModelError(where + ": " + what + " std has an entry <= 0");
  };
  checkStats(x_mean, x_std, x_dim, "x");
  checkStats(tau_mean, tau_std, tau_dim, "tau");
  if (lookup_k < 1) throw ModelError(where + ": lookup k must be >= 1");
  if (lookup_weights.size() != x_dim)
    throw ModelError(where + ": " + std::to_string(lookup_weights.size()) + " look-up weights, expected x_dim = " +
                     std::to_string(x_dim));
  requireFinite(lookup_weights, where, "look-up weights");
  if ((lookup_weights.array() < 0.0).any() || lookup_weights.sum() <= 0.0)
    throw ModelError(where + ": look-up weights must be >= 0 and not all 0");
  if (pairs_x.rows() < 1) throw ModelError(where + ": no expert (x, z) pairs");
  if (pairs_x.cols() != x_dim || pairs_z.cols() != z_dim || pairs_z.rows() != pairs_x.rows())
    throw ModelError(where + ": expert pair table is " + std::to_string(pairs_x.rows()) + "x" +
                     std::to_string(pairs_x.cols()) + " / " + std::to_string(pairs_z.rows()) + "x" +
                     std::to_string(pairs_z.cols()) + ", expected N x " + std::to_string(x_dim) + " / N x " +
                     std::to_string(z_dim));
  if (lookup_k > numPairs()) throw ModelError(where + ": lookup k exceeds the number of expert pairs");
  requireFinite(pairs_x, where, "expert pairs x");
  requireFinite(pairs_z, where, "expert pairs z");
}

void LmtrModel::requireDims(int expected_x_dim, int expected_tau_dim, const std::string& where) const {
  if (x_dim != expected_x_dim || tau_dim != expected_tau_dim)
    throw ModelError(where + ": the model is for x in R^" + std::to_string(x_dim) + ", tau in R^" +
                     std::to_string(tau_dim) + " (kind '" + kind() + "'), this task needs x in R^" +
                     std::to_string(expected_x_dim) + ", tau in R^" + std::to_string(expected_tau_dim));
}

LmtrModel LmtrModel::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError("LMTR model file '" + path + "' cannot be opened: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string data = ss.str();
  const std::string where = "LMTR model '" + path + "'";
  Reader r(data, where);
  char magic[8];
  r.bytes(magic, 8, "the magic");
  if (std::memcmp(magic, kMagic, 8) != 0) throw ModelError(where + " is not an LMTR model file (bad magic)");
  const std::uint32_t version = r.u32("the version");
  if (version != kModelVersion)
    throw ModelError(where + " is format version " + std::to_string(version) + "; this build reads version " +
                     std::to_string(kModelVersion) + " (retrain or re-export it)");
  // The CRC is checked before the body is parsed: any corruption reads as such.
  if (data.size() < 12 + 8 + 4) throw ModelError(where + ": truncated");
  std::uint32_t stored_crc;
  std::memcpy(&stored_crc, data.data() + data.size() - 4, 4);
  if (std::memcmp(data.data() + data.size() - 12, kEndMagic, 8) != 0)
    throw ModelError(where + ": truncated (no end marker)");
  if (crc32(data.data(), data.size() - 4) != stored_crc) throw ModelError(where + ": checksum mismatch (corrupt file)");

  LmtrModel m;
  const std::uint32_t meta_bytes = r.u32("the metadata length");
  if (meta_bytes > data.size()) throw ModelError(where + ": metadata length out of range");
  m.metadata_json.resize(meta_bytes);
  r.bytes(m.metadata_json.data(), meta_bytes, "the metadata");
  m.x_dim = static_cast<int>(r.dim("x_dim", kMaxDim));
  m.tau_dim = static_cast<int>(r.dim("tau_dim", kMaxDim));
  m.z_dim = static_cast<int>(r.dim("z_dim", kMaxDim));
  const std::uint32_t layers = r.dim("the number of layers", 64);
  for (std::uint32_t l = 0; l < layers; ++l) {
    DenseLayer layer;
    const std::uint32_t lin = r.dim("a layer's input size", kMaxDim);
    const std::uint32_t lout = r.dim("a layer's output size", kMaxDim);
    layer.activation = static_cast<Activation>(r.u32("a layer's activation"));
    layer.weight.resize(lout, lin);
    layer.bias.resize(lout);
    r.f64(&layer.weight, "layer weights");
    r.f64(&layer.bias, "layer biases");
    m.decoder.push_back(std::move(layer));
  }
  m.x_mean.resize(m.x_dim);
  m.x_std.resize(m.x_dim);
  m.tau_mean.resize(m.tau_dim);
  m.tau_std.resize(m.tau_dim);
  r.f64(&m.x_mean, "x mean");
  r.f64(&m.x_std, "x std");
  r.f64(&m.tau_mean, "tau mean");
  r.f64(&m.tau_std, "tau std");
  m.lookup_k = static_cast<int>(r.dim("lookup k", 1024));
  const std::uint32_t pairs = r.dim("the number of expert pairs", kMaxPairs);
  m.lookup_weights.resize(m.x_dim);
  r.f64(&m.lookup_weights, "look-up weights");
  m.pairs_x.resize(pairs, m.x_dim);
  m.pairs_z.resize(pairs, m.z_dim);
  r.f64(&m.pairs_x, "expert pairs x");
  r.f64(&m.pairs_z, "expert pairs z");
  char end[8];
  r.bytes(end, 8, "the end marker");
  if (std::memcmp(end, kEndMagic, 8) != 0 || r.pos() + 4 != data.size())
    throw ModelError(where + ": sizes in the file do not add up (end marker not where expected)");
  m.validate(where);
  return m;
}

void LmtrModel::save(const std::string& path) const {
  validate("LMTR model to save as '" + path + "'");
  std::string out(kMagic, 8);
  put<std::uint32_t>(&out, kModelVersion);
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(metadata_json.size()));
  out += metadata_json;
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(x_dim));
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(tau_dim));
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(z_dim));
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(decoder.size()));
  for (const DenseLayer& layer : decoder) {
    put<std::uint32_t>(&out, static_cast<std::uint32_t>(layer.in()));
    put<std::uint32_t>(&out, static_cast<std::uint32_t>(layer.out()));
    put<std::uint32_t>(&out, static_cast<std::uint32_t>(layer.activation));
    putMatrix(&out, layer.weight);
    putMatrix(&out, layer.bias);
  }
  putMatrix(&out, x_mean);
  putMatrix(&out, x_std);
  putMatrix(&out, tau_mean);
  putMatrix(&out, tau_std);
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(lookup_k));
  put<std::uint32_t>(&out, static_cast<std::uint32_t>(numPairs()));
  putMatrix(&out, lookup_weights);
  putMatrix(&out, pairs_x);
  putMatrix(&out, pairs_z);
  out.append(kEndMagic, 8);
  put<std::uint32_t>(&out, crc32(out.data(), out.size()));
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw ModelError("cannot write LMTR model '" + path + "': " + std::strerror(errno));
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  if (!f) throw ModelError("short write to LMTR model '" + path + "'");
}

}  // namespace stride::lmtr
