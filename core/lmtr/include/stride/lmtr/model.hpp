#pragma once
// The trained LMTR model as stored on disk, format version 1 (core/lmtr/README.md): the CVAE's
// decoder p(tau | z, x) as a small MLP, the normalization of x and tau, and the expert (x, z)
// pairs with the weights of the latent look-up. Written by tools/lmtr/train_cvae.py; loaded here
// with every field checked, so a bad file is an error naming what is wrong, never a crash.

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace stride::lmtr {

inline constexpr std::uint32_t kModelVersion = 1;

class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Activation : std::uint32_t { kIdentity = 0, kRelu = 1, kTanh = 2, kElu = 3 };  // ELU: alpha = 1
const char* activationName(Activation a);

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct DenseLayer {
  Activation activation = Activation::kIdentity;
  RowMatrixXd weight;  // out x in: y = act(W u + b)
  Eigen::VectorXd bias;
  int in() const { return static_cast<int>(weight.cols()); }
  int out() const { return static_cast<int>(weight.rows()); }
};

struct LmtrModel {
  std::string metadata_json = "{}";  // kind, field names, training summary (a JSON object)
  int x_dim = 0, tau_dim = 0, z_dim = 0;
  // Decoder input: [z, (x - x_mean) / x_std]; output: (tau - tau_mean) / tau_std.
  std::vector<DenseLayer> decoder;
  Eigen::VectorXd x_mean, x_std, tau_mean, tau_std;
  // Latent look-up: weighted Euclidean distance on normalized x over the expert pairs.
  int lookup_k = 1;                 // 1: the nearest pair's z; > 1: inverse-distance-weighted mean
  Eigen::VectorXd lookup_weights;   // x_dim, >= 0, not all 0
  RowMatrixXd pairs_x;              // num_pairs x x_dim, raw units
  RowMatrixXd pairs_z;              // num_pairs x z_dim

  int numPairs() const { return static_cast<int>(pairs_x.rows()); }
  std::string kind() const;  // metadata "kind", "" if none

  // Throws ModelError naming the file (`where`) and the first inconsistency: layer chaining,
  // dimensions, non-positive std, negative weights, NaN/inf anywhere, bad metadata JSON.
  void validate(const std::string& where = "LMTR model") const;
  // Throws ModelError unless the model is for tasks of this size (e.g. a terrain model given
  // to a flat-ground initializer).
  void requireDims(int expected_x_dim, int expected_tau_dim, const std::string& where = "LMTR model") const;

  // Missing file, wrong magic, other version, truncation, CRC mismatch, bad values: ModelError.
  static LmtrModel load(const std::string& path);
  void save(const std::string& path) const;
};

}  // namespace stride::lmtr
