#pragma once
// Onboard side of LMTR: the decoder f(z; x) -> tau in Eigen and the latent look-up z(x).
// Both size their work buffers once at construction: a call allocates nothing (checked by
// test/lmtr with a counting operator new). Pass contiguous vectors (Eigen::VectorXd or a
// Map): a strided expression bound to the const Ref parameters would be copied into a temporary.
// One instance per thread: the buffers are the instance's.

#include <stride/lmtr/model.hpp>

#include <memory>
#include <vector>

namespace stride::lmtr {

class LmtrDecoder {
 public:
  explicit LmtrDecoder(std::shared_ptr<const LmtrModel> model);
  int xDim() const { return model_->x_dim; }
  int zDim() const { return model_->z_dim; }
  int tauDim() const { return model_->tau_dim; }
  const LmtrModel& model() const { return *model_; }

  // tau = tau_mean + tau_std .* MLP([z, (x - x_mean) ./ x_std]). Wrong sizes or a non-finite
  // input: std::invalid_argument (the only path that allocates).
  void decode(const Eigen::Ref<const Eigen::VectorXd>& z, const Eigen::Ref<const Eigen::VectorXd>& x,
              Eigen::Ref<Eigen::VectorXd> tau);

 private:
  std::shared_ptr<const LmtrModel> model_;
  Eigen::VectorXd buffer_[2];
};

// z from the expert pairs: d(x, x_i)^2 = sum_j w_j ((x_j - x_ij) / x_std_j)^2.
// k = 1 (the default the training script writes) returns the nearest pair's z. Why not a mean:
// neighbours in x may belong to different modes (that is why there is a latent at all), and the
// mean of two modes' z lies between them: the invalid interpolation LMTR exists to avoid. k > 1
// takes the inverse-distance-weighted mean of the k nearest (for latent spaces known to be smooth).
class LatentLookup {
 public:
  explicit LatentLookup(std::shared_ptr<const LmtrModel> model);

  struct Result {
    int nearest = -1;               // index of the nearest expert pair
    double nearest_distance = 0.0;  // its weighted distance
    int neighbours = 0;             // pairs that went into z
  };
  Result lookup(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> z);
  int k() const { return k_; }

 private:
  std::shared_ptr<const LmtrModel> model_;
  RowMatrixXd scaled_pairs_;  // sqrt(w_j) * normalized x of every pair
  Eigen::VectorXd scale_;     // sqrt(w_j) / x_std_j
  Eigen::VectorXd query_;
  int k_ = 1;
  std::vector<int> best_index_;
  std::vector<double> best_d2_;
};

}  // namespace stride::lmtr
