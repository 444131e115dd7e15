// The two-task velocity solvers (ik/solvers.py): primary rows A v = b, imitation v ~ v_sec.
#pragma once

#include <vector>

#include "common.hpp"
#include "limits.hpp"

namespace balance {

struct Solution {
  VectorXd v;            // (nv,)
  bool relaxed = false;  // the primary task (or an inequality) was relaxed
};

// W^-1-free damped pseudo-inverse of a (m, n) applied to rhs (m,) (ik.solvers.damped_solve without weights)
VectorXd damped_solve(const MatrixXd& a, const VectorXd& rhs, double damping, double threshold = 1e-3);

// ik.solvers.QPSolver: min 1/2 ||W (v - v_sec)||^2 + 1/2 eps ||v||^2 subject to A v = b, the bounds and
// the inequalities; the last solution warm-starts the next QP
class QpSolver {
 public:
  QpSolver(const VectorXd& weights, double regularisation, double relax_weight, bool preconditioner)
      : weights_(weights), regularisation_(regularisation), relax_weight_(relax_weight),
        preconditioner_(preconditioner) {}

  // the first com_rows rows of a go soft first; when infeasible the last inequality is dropped first;
  // weights (n,) replace the solver's own for this call (variables beyond them weigh 0)
  Solution solve(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds, int com_rows,
                 const std::vector<Constraint>& inequalities, const VectorXd* weights = nullptr);

  // the equality-constrained optimum if it lies inside the bounds (QPSolver.equality_step); nothing is remembered
  bool equality_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                     VectorXd& v) const;

  // take v as this frame's solution (the next QP's warm start)
  void accept(const VectorXd& v) {
    warm_ = v;
    has_warm_ = true;
  }

 private:
  bool proxqp_solve(MatrixXd hess, VectorXd grad, const MatrixXd& a_full, const VectorXd& b_full, const VectorXd& lo,
                    const VectorXd& hi, const Constraint& every, int n_rows, int soft, VectorXd& v) const;

  VectorXd weights_;
  double regularisation_, relax_weight_;
  bool preconditioner_;
  VectorXd warm_;
  bool has_warm_ = false;
};

}  // namespace balance
