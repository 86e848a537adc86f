#include <stride/spline/phase_spline.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace stride::spline {

NodeSpline::NodeSpline(int num_polys, double dt, int value_offset, int deriv_offset, int node_stride)
    : num_polys_(num_polys), dt_(dt), value_offset_(value_offset), deriv_offset_(deriv_offset),
      node_stride_(node_stride) {
  if (num_polys < 1 || !(dt > 0.0)) throw std::invalid_argument("NodeSpline: need >= 1 polynomial and dt > 0");
}

void NodeSpline::evaluate(const double* params, double t, Eval* out) const {
  int k = static_cast<int>(std::floor(t / dt_));
  k = std::clamp(k, 0, num_polys_ - 1);
  const double s = t - k * dt_;
  out->poly = k;
  out->basis = hermiteBasis(s, dt_);
  const Eigen::Map<const Vec3> x0(params + valueParam(k, 0)), v0(params + derivParam(k, 0));
  const Eigen::Map<const Vec3> x1(params + valueParam(k + 1, 0)), v1(params + derivParam(k + 1, 0));
  const HermiteBasis& b = out->basis;
  out->pos = b.pos.apply<Vec3>(x0, v0, x1, v1);
  out->vel = b.vel.apply<Vec3>(x0, v0, x1, v1);
  out->acc = b.acc.apply<Vec3>(x0, v0, x1, v1);
}

PhaseSpline::PhaseSpline(double t_start, double t_end, std::vector<Phase> phases,
                         std::vector<SplineNode> nodes, int num_params)
    : t_start_(t_start), t_end_(t_end), phases_(std::move(phases)), nodes_(std::move(nodes)),
      num_params_(num_params) {
  if (phases_.empty()) throw std::invalid_argument("PhaseSpline: no phases");
  if (!(t_end_ > t_start_)) throw std::invalid_argument("PhaseSpline: empty window");
  for (size_t j = 0; j < phases_.size(); ++j) {
    const bool last = j + 1 == phases_.size();
    if (last != (phases_[j].duration_param == kRemainder))
      throw std::invalid_argument("PhaseSpline: exactly the last phase takes the remainder of the window");
    if (!last && (phases_[j].duration_param < 0 || phases_[j].duration_param >= num_params_))
      throw std::invalid_argument("PhaseSpline: duration parameter out of range in phase " + std::to_string(j));
    if (phases_[j].polys.empty()) throw std::invalid_argument("PhaseSpline: phase without polynomials");
    for (const auto& p : phases_[j].polys)
      for (int n : p)
        if (n < 0 || n >= static_cast<int>(nodes_.size()))
          throw std::invalid_argument("PhaseSpline: node index out of range");
  }
  for (const auto& n : nodes_)
    for (int d = 0; d < 3; ++d)
      if (n.value_param[d] >= num_params_ || n.deriv_param[d] >= num_params_)
        throw std::invalid_argument("PhaseSpline: node parameter out of range");
}

PhaseSpline::Eval PhaseSpline::makeEval() const {
  Eval e;
  e.dpos.setZero(3, num_params_);
  e.dvel.setZero(3, num_params_);
  e.dacc.setZero(3, num_params_);
  return e;
}

double PhaseSpline::phaseDuration(const double* params, int j) const {
  const Phase& ph = phases_[static_cast<size_t>(j)];
  if (ph.duration_param != kRemainder) return params[ph.duration_param];
  double used = 0.0;
  for (size_t i = 0; i + 1 < phases_.size(); ++i) used += params[phases_[i].duration_param];
  return (t_end_ - t_start_) - used;
}

double PhaseSpline::phaseStart(const double* params, int j) const {
  double t = t_start_;
  for (int i = 0; i < j; ++i) t += params[phases_[static_cast<size_t>(i)].duration_param];
  return t;
}

namespace {
inline Vec3 nodeValue(const SplineNode& n, const double* p) {
  Vec3 v;
  for (int d = 0; d < 3; ++d) v[d] = n.value_param[d] == kConstant ? n.value_const[d] : p[n.value_param[d]];
  return v;
}
inline Vec3 nodeDeriv(const SplineNode& n, const double* p) {
  Vec3 v;
  for (int d = 0; d < 3; ++d) v[d] = n.deriv_param[d] == kConstant ? n.deriv_const[d] : p[n.deriv_param[d]];
  return v;
}
// Adds weight * e_d to the column of each parameterized component of a node.
inline void addNode(const SplineNode& n, double wx, double wv, Eigen::Matrix<double, 3, Eigen::Dynamic>& J) {
  for (int d = 0; d < 3; ++d) {
    if (n.value_param[d] != kConstant) J(d, n.value_param[d]) += wx;
    if (n.deriv_param[d] != kConstant) J(d, n.deriv_param[d]) += wv;
  }
}
}  // namespace

void PhaseSpline::addWeightedHessian(const double* params, double t, const Vec3& weight, Eigen::MatrixXd* H) const {
  const int num_phases = static_cast<int>(phases_.size());
  double start = t_start_;
  int j = 0;
  double Tj = 0.0;
  for (;; ++j) {
    Tj = phaseDuration(params, j);
    if (j == num_phases - 1 || t < start + Tj) break;
    start += Tj;
  }
  const Phase& ph = phases_[static_cast<size_t>(j)];
  const int n = static_cast<int>(ph.polys.size());
  const double Tp = Tj / n;
  int k = static_cast<int>(std::floor((t - start) / Tp));
  k = std::clamp(k, 0, n - 1);
  const double s = t - start - k * Tp;
  const SplineNode& na = nodes_[static_cast<size_t>(ph.polys[static_cast<size_t>(k)][0])];
  const SplineNode& nb = nodes_[static_cast<size_t>(ph.polys[static_cast<size_t>(k)][1])];
  const Vec3 x0 = nodeValue(na, params), v0 = nodeDeriv(na, params);
  const Vec3 x1 = nodeValue(nb, params), v1 = nodeDeriv(nb, params);
  const HermiteBasis b = hermiteBasis(s, Tp);
  // Tp and s are affine in the independent durations D_m: dTp/dD_m = alpha_m, ds/dD_m = beta_m.
  const bool in_last = j == num_phases - 1;
  const int nd = num_phases - 1;
  double alpha[8] = {0}, beta[8] = {0};
  for (int m = 0; m < nd && m < 8; ++m) {
    alpha[m] = in_last ? -1.0 / n : (m == j ? 1.0 / n : 0.0);
    beta[m] = -(m < j ? 1.0 : 0.0) - k * alpha[m];
  }
  const double P_TT = weight.dot(b.pos_dTdT.apply<Vec3>(x0, v0, x1, v1));
  const double P_Ts = weight.dot(b.vel_dT.apply<Vec3>(x0, v0, x1, v1));
  const double P_ss = weight.dot(b.acc.apply<Vec3>(x0, v0, x1, v1));
  for (int m = 0; m < nd; ++m) {
    const int cm = phases_[static_cast<size_t>(m)].duration_param;
    for (int q = 0; q < nd; ++q) {
      const int cq = phases_[static_cast<size_t>(q)].duration_param;
      (*H)(cm, cq) += P_TT * alpha[m] * alpha[q] + P_Ts * (alpha[m] * beta[q] + beta[m] * alpha[q]) +
                      P_ss * beta[m] * beta[q];
    }
    // Mixed with node parameters: d/dD_m of the node weights.
    auto mixed = [&](const SplineNode& nn, double wTx, double wsx, double wTv, double wsv) {
      for (int d = 0; d < 3; ++d) {
        if (nn.value_param[d] != kConstant) {
          const double v = weight[d] * (wTx * alpha[m] + wsx * beta[m]);
          (*H)(cm, nn.value_param[d]) += v;
          (*H)(nn.value_param[d], cm) += v;
        }
        if (nn.deriv_param[d] != kConstant) {
          const double v = weight[d] * (wTv * alpha[m] + wsv * beta[m]);
          (*H)(cm, nn.deriv_param[d]) += v;
          (*H)(nn.deriv_param[d], cm) += v;
        }
      }
    };
    mixed(na, b.pos_dT.x0, b.vel.x0, b.pos_dT.v0, b.vel.v0);
    mixed(nb, b.pos_dT.x1, b.vel.x1, b.pos_dT.v1, b.vel.v1);
  }
}

void PhaseSpline::evaluate(const double* params, double t, Eval* out, bool with_jacobian) const {
  const int num_phases = static_cast<int>(phases_.size());
  // Locate the phase: t belongs to phase j when it is before the phase's end (last phase: always).
  double start = t_start_;
  int j = 0;
  double Tj = 0.0;
  for (;; ++j) {
    Tj = phaseDuration(params, j);
    if (j == num_phases - 1 || t < start + Tj) break;
    start += Tj;
  }
  const Phase& ph = phases_[static_cast<size_t>(j)];
  const int n = static_cast<int>(ph.polys.size());
  const double Tp = Tj / n;
  int k = static_cast<int>(std::floor((t - start) / Tp));
  k = std::clamp(k, 0, n - 1);
  const double s = t - start - k * Tp;
  out->phase = j;
  out->poly = k;
  out->local_t = s;

  const SplineNode& na = nodes_[static_cast<size_t>(ph.polys[static_cast<size_t>(k)][0])];
  const SplineNode& nb = nodes_[static_cast<size_t>(ph.polys[static_cast<size_t>(k)][1])];
  const Vec3 x0 = nodeValue(na, params), v0 = nodeDeriv(na, params);
  const Vec3 x1 = nodeValue(nb, params), v1 = nodeDeriv(nb, params);
  const HermiteBasis b = hermiteBasis(s, Tp);
  out->pos = b.pos.apply<Vec3>(x0, v0, x1, v1);
  out->vel = b.vel.apply<Vec3>(x0, v0, x1, v1);
  out->acc = b.acc.apply<Vec3>(x0, v0, x1, v1);
  if (!with_jacobian) return;

  out->dpos.setZero();
  out->dvel.setZero();
  out->dacc.setZero();
  addNode(na, b.pos.x0, b.pos.v0, out->dpos);
  addNode(nb, b.pos.x1, b.pos.v1, out->dpos);
  addNode(na, b.vel.x0, b.vel.v0, out->dvel);
  addNode(nb, b.vel.x1, b.vel.v1, out->dvel);
  addNode(na, b.acc.x0, b.acc.v0, out->dacc);
  addNode(nb, b.acc.x1, b.acc.v1, out->dacc);

  // Durations. Earlier phases shift the polynomial (d/dT = -d/dt); this phase's duration
  // stretches it (1/n d/dT_poly) and shifts its start (-k/n d/dt).
  const Vec3 jerk = b.jerk.apply<Vec3>(x0, v0, x1, v1);
  const Vec3 own_pos = (b.pos_dT.apply<Vec3>(x0, v0, x1, v1) - k * out->vel) / n;
  const Vec3 own_vel = (b.vel_dT.apply<Vec3>(x0, v0, x1, v1) - k * out->acc) / n;
  const Vec3 own_acc = (b.acc_dT.apply<Vec3>(x0, v0, x1, v1) - k * jerk) / n;
  const bool in_last = j == num_phases - 1;
  for (int i = 0; i < num_phases - 1; ++i) {
    const int col = phases_[static_cast<size_t>(i)].duration_param;
    Vec3 dp = Vec3::Zero(), dv = Vec3::Zero(), da = Vec3::Zero();
    if (i < j) {
      dp = -out->vel;
      dv = -out->acc;
      da = -jerk;
    } else if (i == j) {
      dp = own_pos;
      dv = own_vel;
      da = own_acc;
    }
    if (in_last) {  // the last duration is the window minus all others
      dp -= own_pos;
      dv -= own_vel;
      da -= own_acc;
    }
    out->dpos.col(col) += dp;
    out->dvel.col(col) += dv;
    out->dacc.col(col) += da;
  }
}

}  // namespace stride::spline
