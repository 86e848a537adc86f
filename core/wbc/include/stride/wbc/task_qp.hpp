#pragma once
// A dense QP  min 1/2 x'Hx + g'x  s.t.  A x = b,  l <= C x <= u  of fixed size, solved with
// ProxSuite's dense ProxQP: set up once, then updated and warm-started from the previous
// solution every tick. The problem matrices are public and filled in place by the caller.
// ProxSuite's headers stay in task_qp.cpp (one slow translation unit).

#include <Eigen/Core>

#include <memory>

namespace stride::wbc {

class TaskQp {
 public:
  TaskQp(int n, int n_eq, int n_in, int max_iter, int max_iter_in, double eps_abs);
  ~TaskQp();
  TaskQp(const TaskQp&) = delete;
  TaskQp& operator=(const TaskQp&) = delete;

  Eigen::MatrixXd H, A, C;
  Eigen::VectorXd g, b, l, u;

  // Solves with the current matrices. The first call (or after requestSetup) runs ProxQP's
  // setup; later calls update the model in place and warm-start. Returns true when converged.
  bool solve();
  void requestSetup() { needs_setup_ = true; }
  const Eigen::VectorXd& x() const { return x_; }
  int iterations() const { return iterations_; }
  double primalResidual() const { return primal_residual_; }
  int setups() const { return setups_; }
  int lastStatus() const { return last_status_; }  // ProxQP's QPSolverOutput
  // Recompute the equilibration on every update (else the set-up's is kept).
  void setUpdatePreconditioner(bool on) { update_preconditioner_ = on; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::VectorXd x_;
  bool needs_setup_ = true;
  int iterations_ = 0;
  double primal_residual_ = 0.0;
  int setups_ = 0;
  int last_status_ = 0;
  bool update_preconditioner_ = false;
};

}  // namespace stride::wbc
