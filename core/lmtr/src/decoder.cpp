#include <stride/lmtr/decoder.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace stride::lmtr {

LmtrDecoder::LmtrDecoder(std::shared_ptr<const LmtrModel> model) : model_(std::move(model)) {
  if (!model_) throw std::invalid_argument("LmtrDecoder: null model");
  model_->validate();
  int width = model_->z_dim + model_->x_dim;
  for (const DenseLayer& layer : model_->decoder) width = std::max(width, layer.out());
  buffer_[0].setZero(width);
  buffer_[1].setZero(width);
}

void LmtrDecoder::decode(const Eigen::Ref<const Eigen::VectorXd>& z, const Eigen::Ref<const Eigen::VectorXd>& x,
                         Eigen::Ref<Eigen::VectorXd> tau) {
  const LmtrModel& m = *model_;
  if (z.size() != m.z_dim || x.size() != m.x_dim || tau.size() != m.tau_dim)
    throw std::invalid_argument("LmtrDecoder::decode: sizes z " + std::to_string(z.size()) + ", x " +
                                std::to_string(x.size()) + ", tau " + std::to_string(tau.size()) + "; the model has " +
                                std::to_string(m.z_dim) + ", " + std::to_string(m.x_dim) + ", " +
                                std::to_string(m.tau_dim));
  if (!z.allFinite() || !x.allFinite()) throw std::invalid_argument("LmtrDecoder::decode: NaN or inf in z or x");
  Eigen::VectorXd* in = &buffer_[0];
  Eigen::VectorXd* out = &buffer_[1];
  in->head(m.z_dim) = z;
  in->segment(m.z_dim, m.x_dim) = (x - m.x_mean).cwiseQuotient(m.x_std);
  for (const DenseLayer& layer : m.decoder) {
    auto y = out->head(layer.out());
    y.noalias() = layer.weight * in->head(layer.in());
    y += layer.bias;
    switch (layer.activation) {
      case Activation::kIdentity: break;
      case Activation::kRelu: y = y.cwiseMax(0.0); break;
      case Activation::kTanh: y = y.array().tanh().matrix(); break;
      case Activation::kElu:
        for (Eigen::Index i = 0; i < y.size(); ++i) y[i] = y[i] > 0.0 ? y[i] : std::expm1(y[i]);
        break;
    }
    std::swap(in, out);
  }
  tau = m.tau_mean + in->head(m.tau_dim).cwiseProduct(m.tau_std);
}

LatentLookup::LatentLookup(std::shared_ptr<const LmtrModel> model) : model_(std::move(model)) {
  if (!model_) throw std::invalid_argument("LatentLookup: null model");
  model_->validate();
  const LmtrModel& m = *model_;
  scale_ = m.lookup_weights.cwiseSqrt().cwiseQuotient(m.x_std);
  scaled_pairs_.resize(m.numPairs(), m.x_dim);
  for (int i = 0; i < m.numPairs(); ++i)
    scaled_pairs_.row(i) = (m.pairs_x.row(i) - m.x_mean.transpose()).cwiseProduct(scale_.transpose());
  query_.setZero(m.x_dim);
  k_ = m.lookup_k;
  best_index_.assign(static_cast<std::size_t>(k_), -1);
  best_d2_.assign(static_cast<std::size_t>(k_), std::numeric_limits<double>::infinity());
}

LatentLookup::Result LatentLookup::lookup(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> z) {
  const LmtrModel& m = *model_;
  if (x.size() != m.x_dim || z.size() != m.z_dim)
    throw std::invalid_argument("LatentLookup::lookup: sizes x " + std::to_string(x.size()) + ", z " +
                                std::to_string(z.size()) + "; the model has " + std::to_string(m.x_dim) + ", " +
                                std::to_string(m.z_dim));
  if (!x.allFinite()) throw std::invalid_argument("LatentLookup::lookup: NaN or inf in x");
  query_ = (x - m.x_mean).cwiseProduct(scale_);
  std::fill(best_d2_.begin(), best_d2_.end(), std::numeric_limits<double>::infinity());
  std::fill(best_index_.begin(), best_index_.end(), -1);
  const auto k = static_cast<std::size_t>(k_);
  // Brute force: a few thousand pairs of a few dozen dimensions is tens of microseconds.
  for (int i = 0; i < m.numPairs(); ++i) {
    const double d2 = (scaled_pairs_.row(i).transpose() - query_).squaredNorm();
    if (d2 >= best_d2_[k - 1]) continue;
    std::size_t pos = k - 1;
    while (pos > 0 && best_d2_[pos - 1] > d2) {
      best_d2_[pos] = best_d2_[pos - 1];
      best_index_[pos] = best_index_[pos - 1];
      --pos;
    }
    best_d2_[pos] = d2;
    best_index_[pos] = i;
  }
  Result r;
  r.nearest = best_index_[0];
  r.nearest_distance = std::sqrt(best_d2_[0]);
  if (k == 1 || r.nearest_distance == 0.0) {
    z = m.pairs_z.row(r.nearest).transpose();
    r.neighbours = 1;
    return r;
  }
  z.setZero();
  double total = 0.0;
  for (std::size_t j = 0; j < k; ++j) {
    const double w = 1.0 / std::sqrt(best_d2_[j]);
    z += w * m.pairs_z.row(best_index_[j]).transpose();
    total += w;
  }
  z /= total;
  r.neighbours = k_;
  return r;
}

}  // namespace stride::lmtr
