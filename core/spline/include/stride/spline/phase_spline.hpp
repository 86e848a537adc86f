#pragma once
// Splines made of cubic Hermite polynomials whose nodes are (partly) optimization parameters.
//
// NodeSpline: uniform polynomials of fixed duration (the base: one node every dt_base-poly).
// PhaseSpline: a sequence of phases whose durations are parameters (TOWR's phase-based
// parametrization); each phase is split into a fixed number of polynomials of equal duration, so
// the node layout and the polynomial durations follow the phase durations. The last phase takes
// what is left of the window [t_start, t_end], so the window itself has a constant length.
//
// Both evaluate value, first and second time derivative at a global time t together with their
// Jacobians with respect to the parameters (node values and phase durations). Evaluation does not
// allocate: the caller keeps one PhaseSpline::Eval per spline, sized by makeEval().

#include <stride/spline/hermite.hpp>

#include <Eigen/Core>

#include <array>
#include <vector>

namespace stride::spline {

using Vec3 = Eigen::Vector3d;
inline constexpr int kConstant = -1;  // a node component that is not a parameter

// One node: value and derivative in 3D; each component is a parameter index or a constant.
struct SplineNode {
  std::array<int, 3> value_param{kConstant, kConstant, kConstant};
  std::array<int, 3> deriv_param{kConstant, kConstant, kConstant};
  Vec3 value_const = Vec3::Zero();
  Vec3 deriv_const = Vec3::Zero();
};

// Uniform spline over [0, dt * num_polys]; node k's value components are the parameters
// value_offset + k * node_stride + {0,1,2}, its derivative deriv_offset + k * node_stride + {0,1,2}.
class NodeSpline {
 public:
  NodeSpline() = default;
  NodeSpline(int num_polys, double dt, int value_offset, int deriv_offset, int node_stride);

  struct Eval {
    int poly = 0;          // polynomial index: nodes poly and poly + 1
    HermiteBasis basis;    // weights of (x0, v0, x1, v1) = (node poly, node poly + 1)
    Vec3 pos, vel, acc;
  };
  void evaluate(const double* params, double t, Eval* out) const;
  // Parameter index of a component of node k (value or derivative).
  int valueParam(int node, int dim) const { return value_offset_ + node * node_stride_ + dim; }
  int derivParam(int node, int dim) const { return deriv_offset_ + node * node_stride_ + dim; }
  int numPolys() const { return num_polys_; }
  int numNodes() const { return num_polys_ + 1; }
  double dt() const { return dt_; }
  double duration() const { return dt_ * num_polys_; }

 private:
  int num_polys_ = 0;
  double dt_ = 0.1;
  int value_offset_ = 0, deriv_offset_ = 0, node_stride_ = 0;
};

class PhaseSpline {
 public:
  static constexpr int kRemainder = -1;  // duration_param of the last phase

  struct Phase {
    int duration_param = kRemainder;  // parameter index of this phase's duration
    bool contact = false;             // a label for the caller (stance / swing)
    // Polynomials of this phase in order: node indices at their start and end.
    std::vector<std::array<int, 2>> polys;
  };

  struct Eval {
    Vec3 pos, vel, acc;
    // 3 x num_params Jacobians of pos, vel, acc.
    Eigen::Matrix<double, 3, Eigen::Dynamic> dpos, dvel, dacc;
    int phase = 0;        // phase containing t
    int poly = 0;         // polynomial within that phase
    double local_t = 0;   // time since the polynomial's start
  };

  PhaseSpline() = default;
  // num_params: length of the parameter vector the indices refer to. Only the last phase may be
  // kRemainder, and it must be.
  PhaseSpline(double t_start, double t_end, std::vector<Phase> phases, std::vector<SplineNode> nodes,
              int num_params);

  Eval makeEval() const;
  // with_jacobian = false leaves dpos/dvel/dacc untouched.
  void evaluate(const double* params, double t, Eval* out, bool with_jacobian = true) const;

  // H += sum_d weight_d * d^2 pos_d / d params^2 (num_params x num_params, both triangles).
  // Only durations have second derivatives (with themselves and with node parameters).
  void addWeightedHessian(const double* params, double t, const Vec3& weight, Eigen::MatrixXd* H) const;

  // Duration of phase j at these parameters (the last phase: what is left of the window).
  double phaseDuration(const double* params, int j) const;
  double phaseStart(const double* params, int j) const;
  int numPhases() const { return static_cast<int>(phases_.size()); }
  const Phase& phase(int j) const { return phases_[static_cast<size_t>(j)]; }
  const SplineNode& node(int i) const { return nodes_[static_cast<size_t>(i)]; }
  double tStart() const { return t_start_; }
  double tEnd() const { return t_end_; }
  int numParams() const { return num_params_; }

 private:
  double t_start_ = 0.0, t_end_ = 0.0;
  std::vector<Phase> phases_;
  std::vector<SplineNode> nodes_;
  int num_params_ = 0;
};

}  // namespace stride::spline
