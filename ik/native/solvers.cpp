// The two-task velocity solvers (ik/solvers.py).

#include "solvers.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <optional>

namespace balance {

namespace {

using MatRef = Eigen::Ref<const MatrixXd>;
using VecRef = Eigen::Ref<const VectorXd>;

std::optional<MatRef> ref_of(const std::optional<MatrixXd>& m) {
  if (!m) return std::nullopt;
  return MatRef(*m);
}
std::optional<VecRef> ref_of(const std::optional<VectorXd>& v) {
  if (!v) return std::nullopt;
  return VecRef(*v);
}

// the bounds with +-inf replaced by +-kFree
void finite_bounds(const Bounds& bounds, VectorXd& lo, VectorXd& hi) {
  const Eigen::Index n = bounds.lower.size();
  lo.resize(n);
  hi.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    lo(i) = std::isfinite(bounds.lower(i)) ? bounds.lower(i) : -kFree;
    hi(i) = std::isfinite(bounds.upper(i)) ? bounds.upper(i) : kFree;
  }
}

}  // namespace

VectorXd damped_solve(const MatrixXd& a, const VectorXd& rhs, double damping, double threshold) {
  MatrixXd gram = a * a.transpose();
  double lam2 = damping * damping;
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(gram, Eigen::EigenvaluesOnly);
  const double smin2 = eig.eigenvalues()(0);
  if (smin2 < threshold * threshold) lam2 += (1.0 - std::max(smin2, 0.0) / (threshold * threshold)) * 1e-4;
  gram.diagonal().array() += lam2;
  Eigen::LLT<MatrixXd> llt(gram);
  return a.transpose() * llt.solve(rhs);
}

Solution QpSolver::solve(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                         int com_rows, const std::vector<Constraint>& inequalities, const VectorXd* weights) {
  const int n = static_cast<int>(a.cols()), m = static_cast<int>(a.rows());
  // the balance step adds variables (the soles' internal wrench) after v on some frames: weight 0
  const VectorXd& given = weights != nullptr ? *weights : weights_;
  const Eigen::Index k = std::min<Eigen::Index>(n, given.size());
  VectorXd w = VectorXd::Zero(n);
  w.head(k) = given.head(k);
  const VectorXd diag = w.array() + regularisation_;
  VectorXd lo, hi;
  finite_bounds(bounds, lo, hi);
  const Constraint every = stack(inequalities, n);
  const int n_all = static_cast<int>(every.G.rows());
  // fast path: the equality-constrained optimum is the QP's solution when it meets the bounds and rows
  {
    const VectorXd target = (v_sec.array() * w.array() / diag.array()).matrix();
    const VectorXd inv = diag.cwiseInverse();
    const MatrixXd ainv = a * inv.asDiagonal();
    MatrixXd gram = ainv * a.transpose();
    Eigen::LLT<MatrixXd> llt(gram);
    if (llt.info() == Eigen::Success) {
      const VectorXd lam = llt.solve(b - a * target);
      const VectorXd v = target + inv.cwiseProduct(a.transpose() * lam);
      bool ok = (v.array() >= lo.array()).all() && (v.array() <= hi.array()).all();
      if (ok && !inequalities.empty()) ok = ((every.G * v - every.h).array() <= 0.0).all();
      if (ok) {
        accept(v);
        return {v, false};
      }
    }
  }
  const MatrixXd hess = diag.asDiagonal();
  const VectorXd grad = -(w.array() * v_sec.array()).matrix();
  struct Attempt {
    int soft;  // rows of A made soft (a prefix)
    int rows;  // inequality rows kept (a prefix of every)
  };
  // all hard; CoM soft; CoM soft without the last inequality, ... without any; everything soft
  std::vector<Attempt> attempts{{0, n_all}, {com_rows, n_all}};
  int kept = n_all;
  for (auto it = inequalities.rbegin(); it != inequalities.rend(); ++it) {
    kept -= static_cast<int>(it->G.rows());
    attempts.push_back({com_rows, kept});
  }
  attempts.push_back({m, 0});
  for (const Attempt& at : attempts) {
    VectorXd v;
    if (!proxqp_solve(hess, grad, a, b, lo, hi, every, at.rows, at.soft, v)) continue;
    if (at.soft < m && (a.bottomRows(m - at.soft) * v - b.tail(m - at.soft)).norm() > 1e-6) continue;
    accept(v);
    return {v.cwiseMax(lo).cwiseMin(hi), at.soft > 0 || at.rows < n_all};
  }
  has_warm_ = false;
  return {v_sec.cwiseMax(lo).cwiseMin(hi), true};
}

bool QpSolver::equality_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const Bounds& bounds,
                             VectorXd& v) const {
  const VectorXd& w = weights_;
  const VectorXd diag = w.array() + regularisation_;
  const VectorXd target = (v_sec.array() * w.array() / diag.array()).matrix();
  const VectorXd inv = diag.cwiseInverse();
  MatrixXd gram = (a * inv.asDiagonal()) * a.transpose();
  Eigen::LLT<MatrixXd> llt(gram);
  if (llt.info() != Eigen::Success) return false;
  v = target + inv.cwiseProduct(a.transpose() * llt.solve(b - a * target));
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    const double lo = std::isfinite(bounds.lower(i)) ? bounds.lower(i) : -kFree;
    const double hi = std::isfinite(bounds.upper(i)) ? bounds.upper(i) : kFree;
    if (v(i) < lo || v(i) > hi) return false;
  }
  return true;
}

bool QpSolver::proxqp_solve(MatrixXd hess, VectorXd grad, const MatrixXd& a_full, const VectorXd& b_full,
                            const VectorXd& lo, const VectorXd& hi, const Constraint& every, int n_rows, int soft,
                            VectorXd& v) const {
  namespace pq = proxsuite::proxqp;
  const int m = static_cast<int>(a_full.rows());
  if (soft > 0) {
    const MatrixXd as = a_full.topRows(soft);
    hess += relax_weight_ * as.transpose() * as;
    grad -= relax_weight_ * as.transpose() * b_full.head(soft);
  }
  const int n_eq = m - soft;
  // joint bounds as proxsuite's box constraints, the ZMP/friction rows as general inequalities
  std::optional<MatrixXd> c;
  std::optional<VectorXd> c_lo, c_hi;
  if (n_rows > 0) {
    c = every.G.topRows(n_rows);
    c_lo = VectorXd::Constant(n_rows, -1e12);
    c_hi = every.h.head(n_rows);
  }
  std::optional<MatrixXd> a_eq;
  std::optional<VectorXd> b_eq;
  if (n_eq > 0) {
    a_eq = a_full.bottomRows(n_eq);
    b_eq = b_full.tail(n_eq);
  }
  // the last solution warm-starts the QP when it has this QP's variables
  const bool warm = has_warm_ && warm_.size() == hess.rows();
  std::optional<VectorXd> x0;
  if (warm) x0 = warm_;
  const auto guess = warm ? pq::InitialGuessStatus::WARM_START
                               : pq::InitialGuessStatus::EQUALITY_CONSTRAINED_INITIAL_GUESS;
  pq::Results<double> res = pq::dense::solve<double>(
      hess, grad, ref_of(a_eq), ref_of(b_eq), ref_of(c), ref_of(c_lo), ref_of(c_hi), VecRef(lo), VecRef(hi),
      ref_of(x0), std::nullopt, std::nullopt, 1e-9, std::nullopt, std::nullopt, std::nullopt, std::nullopt,
      std::nullopt, preconditioner_, false, 4000, guess);
  if (res.info.status != pq::QPSolverOutput::PROXQP_SOLVED) return false;
  v = res.x;
  const double tol = 1e-6;
  if ((v.array() < lo.array() - tol).any() || (v.array() > hi.array() + tol).any()) return false;
  if (n_rows > 0) {
    const VectorXd h = every.h.head(n_rows);
    const VectorXd lhs = every.G.topRows(n_rows) * v;
    if ((lhs.array() > h.array() + 1e-6 * (1.0 + h.array().abs())).any()) return false;
  }
  return true;
}

}  // namespace balance
