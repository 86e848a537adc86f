#include "stride/wbc/task_qp.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include <cmath>

namespace stride::wbc {

struct TaskQp::Impl {
  Impl(int n, int n_eq, int n_in) : qp(n, n_eq, n_in) {}
  proxsuite::proxqp::dense::QP<double> qp;
};

TaskQp::TaskQp(int n, int n_eq, int n_in, int max_iter, int max_iter_in, double eps_abs)
    : H(Eigen::MatrixXd::Zero(n, n)),
      A(Eigen::MatrixXd::Zero(n_eq, n)),
      C(Eigen::MatrixXd::Zero(n_in, n)),
      g(Eigen::VectorXd::Zero(n)),
      b(Eigen::VectorXd::Zero(n_eq)),
      l(Eigen::VectorXd::Zero(n_in)),
      u(Eigen::VectorXd::Zero(n_in)),
      impl_(std::make_unique<Impl>(n, n_eq, n_in)),
      x_(Eigen::VectorXd::Zero(n)) {
  auto& s = impl_->qp.settings;
  s.eps_abs = eps_abs;
  s.eps_rel = 0.0;
  s.max_iter = max_iter;
  s.verbose = false;
  // The infeasibility test fired on feasible problems (near-degenerate rows: pinned swing
  // forces at their zero bound); the WBC problem is feasible by construction, so it is made
  // strict and the iteration caps bound the time instead.
  s.eps_primal_inf = 1e-14;
  s.eps_dual_inf = 1e-14;
  s.max_iter_in = max_iter_in;
  s.compute_timings = false;  // no clocks inside core; the runtime times the tick
  s.initial_guess = proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
}

TaskQp::~TaskQp() = default;

bool TaskQp::solve() {
  auto& qp = impl_->qp;
  if (needs_setup_) {
    // Setup computes the equilibration and factorizes; with WARM_START_WITH_PREVIOUS_RESULT the
    // first solve starts from zeros.
    qp.init(H, g, A, b, C, l, u);
    needs_setup_ = false;
    ++setups_;
  } else {
    qp.update(H, g, A, b, C, l, u, update_preconditioner_);
  }
  qp.solve();
  const auto& info = qp.results.info;
  iterations_ = static_cast<int>(info.iter);
  primal_residual_ = info.pri_res;
  const bool finite = qp.results.x.allFinite();
  last_status_ = static_cast<int>(info.status);
  const bool ok = finite && info.status == proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED;
  if (finite) x_ = qp.results.x;
  if (!finite) needs_setup_ = true;  // a broken warm start is not reused
  return ok;
}

}  // namespace stride::wbc
