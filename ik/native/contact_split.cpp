// The ground wrench split between the soles and the joint torques of a trajectory
// (ik/contact_wrenches.py), compiled: the same steps and tolerances as ContactWrenchSplitter.split.

#include "contact_split.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <proxsuite/proxqp/dense/dense.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <optional>
#include <stdexcept>

namespace balance {

namespace {

namespace pq = proxsuite::proxqp;
using MatRef = Eigen::Ref<const MatrixXd>;
using VecRef = Eigen::Ref<const VectorXd>;

constexpr double kClosestWeight = 1e6;

// the QP in units of the base wrench (max |target|, at least 1)
double scale_of(const VectorXd& target) { return std::max(target.cwiseAbs().maxCoeff(), 1.0); }

// the least-torque split without the cones (KKT of the equality-constrained problem); false when the
// system is singular (_kkt_split)
bool kkt_split(const MatrixXd& hess, const VectorXd& grad, const MatrixXd& base, const VectorXd& target, VectorXd& w) {
  const Eigen::Index n = hess.rows(), m = base.rows();
  MatrixXd kkt = MatrixXd::Zero(n + m, n + m);
  kkt.topLeftCorner(n, n) = hess;
  kkt.topRightCorner(n, m) = base.transpose();
  kkt.bottomLeftCorner(m, n) = base;
  VectorXd rhs(n + m);
  rhs << -grad, target;
  const Eigen::PartialPivLU<MatrixXd> lu(kkt);
  // numpy raises LinAlgError on an exactly singular pivot
  if ((lu.matrixLU().diagonal().array() == 0.0).any()) return false;
  const VectorXd x = lu.solve(rhs);
  if (!x.allFinite()) return false;
  w = x.head(n);
  return true;
}

// the least-torque split inside the cones' rows (ContactWrenchSplitter._solve)
bool solve_inside(const MatrixXd& hess, const VectorXd& grad, const MatrixXd& base, const VectorXd& target,
                  const MatrixXd& rows, VectorXd& w) {
  const double scale = scale_of(target);
  const Eigen::Index row = rows.rows();
  const MatrixXd h = hess * scale;
  const VectorXd b = target / scale;
  const VectorXd lo = VectorXd::Constant(row, -1e20), hi = VectorXd::Zero(row);
  const pq::Results<double> res = pq::dense::solve<double>(
      MatRef(h), VecRef(grad), MatRef(base), VecRef(b), MatRef(rows), VecRef(lo), VecRef(hi), std::nullopt,
      std::nullopt, std::nullopt, 1e-10, std::nullopt, std::nullopt, std::nullopt, std::nullopt, std::nullopt,
      true, false, 2000);
  if (res.info.status != pq::QPSolverOutput::PROXQP_SOLVED) return false;
  w = res.x * scale;
  if ((rows * w).maxCoeff() > 1e-6 * scale) return false;
  if ((base * w - target).cwiseAbs().maxCoeff() > 1e-6 * scale) return false;
  return true;
}

// the base rows as a heavily weighted target inside the loose cones (ContactWrenchSplitter._closest)
VectorXd closest(const MatrixXd& hess, const VectorXd& grad, const MatrixXd& base, const VectorXd& target,
                 const MatrixXd& rows) {
  const double scale = scale_of(target);
  const Eigen::Index row = rows.rows();
  const MatrixXd lhs = (hess + kClosestWeight * base.transpose() * base) * scale;
  const VectorXd rhs = grad - kClosestWeight * base.transpose() * target;
  const VectorXd lo = VectorXd::Constant(row, -1e20), hi = VectorXd::Zero(row);
  const pq::Results<double> res = pq::dense::solve<double>(
      MatRef(lhs), VecRef(rhs), std::nullopt, std::nullopt, MatRef(rows), VecRef(lo), VecRef(hi), std::nullopt,
      std::nullopt, std::nullopt, 1e-10, std::nullopt, std::nullopt, std::nullopt, std::nullopt, std::nullopt,
      true, false, 4000);
  return res.x * scale;
}

}  // namespace

int least_torque_split(const MatrixXd& hess, const VectorXd& grad, const MatrixXd& base, const VectorXd& target,
                       const MatrixXd& cone_rows, const MatrixXd& loose_rows, bool closest_fallback, VectorXd& w) {
  VectorXd free;
  const bool has_free = kkt_split(hess, grad, base, target, free);
  if (has_free && (cone_rows * free).maxCoeff() <= -1e-9 * scale_of(target)) {
    w = free;
    return 2;
  }
  if (solve_inside(hess, grad, base, target, cone_rows, w)) return 2;
  if (solve_inside(hess, grad, base, target, loose_rows, w)) return 1;
  w = (closest_fallback || !has_free) ? closest(hess, grad, base, target, loose_rows) : free;
  return 0;
}

void split_contacts(const pinocchio::Model& model, const MatrixXd& configurations, const MatrixXd& velocities,
                    const MatrixXd& accelerations, const VectorXi& sole_frames, const VectorXi& idx_v,
                    const VectorXd& inv_sq_torque_limits, const MatrixXd& cone_rows, const MatrixXd& loose_rows,
                    double regularisation, MatrixXd& wrenches, MatrixXd& torques, VectorXi& levels,
                    MatrixXd& residual) {
  const Eigen::Index n = configurations.rows(), s = sole_frames.size(), nw = 6 * s, nj = idx_v.size();
  if (configurations.cols() != model.nq) throw std::invalid_argument("configurations must have nq columns");
  if (velocities.rows() != n || velocities.cols() != model.nv || accelerations.rows() != n ||
      accelerations.cols() != model.nv)
    throw std::invalid_argument("velocities and accelerations must be (N, nv) as the configurations");
  if (inv_sq_torque_limits.size() != nj) throw std::invalid_argument("one torque limit per velocity index");
  if (cone_rows.cols() != nw || loose_rows.cols() != nw || cone_rows.rows() == 0 || loose_rows.rows() == 0)
    throw std::invalid_argument("the cone rows must be (M, 6 * soles), M > 0");
  for (Eigen::Index i = 0; i < s; ++i)
    if (sole_frames(i) < 0 || sole_frames(i) >= static_cast<int>(model.nframes))
      throw std::invalid_argument("a sole frame id is out of range");
  for (Eigen::Index j = 0; j < nj; ++j)
    if (idx_v(j) < 0 || idx_v(j) >= model.nv) throw std::invalid_argument("a velocity index is out of range");

  pinocchio::Data data(model);
  wrenches.resize(n, nw);
  torques.resize(n, nj);
  levels.resize(n);
  residual.resize(n, 6);
  pinocchio::Data::Matrix6x frame_jac(6, model.nv);
  MatrixXd jac(model.nv, nw);    // the soles' J_i^T side by side
  MatrixXd joints(nj, nw);
  VectorXd tau_j(nj);
  for (Eigen::Index k = 0; k < n; ++k) {
    const VectorXd q = configurations.row(k).transpose();
    const VectorXd tau = pinocchio::rnea(model, data, q, VectorXd(velocities.row(k).transpose()),
                                         VectorXd(accelerations.row(k).transpose()));
    // the LOCAL Jacobian along each sole's chain only (Python: computeJointJacobians + getFrameJacobian
    // over the whole tree; the same to rounding)
    for (Eigen::Index i = 0; i < s; ++i) {
      frame_jac.setZero();
      pinocchio::computeFrameJacobian(model, data, q, static_cast<pinocchio::FrameIndex>(sole_frames(i)),
                                      pinocchio::LOCAL, frame_jac);
      jac.middleCols(6 * i, 6) = frame_jac.transpose();
    }
    const MatrixXd base = jac.topRows(6);
    for (Eigen::Index j = 0; j < nj; ++j) {
      joints.row(j) = jac.row(idx_v(j));
      tau_j(j) = tau(idx_v(j));
    }
    const VectorXd target = tau.head(6);
    MatrixXd hess = joints.transpose() * inv_sq_torque_limits.asDiagonal() * joints;
    hess.diagonal().array() += regularisation;
    const VectorXd grad = -joints.transpose() * inv_sq_torque_limits.cwiseProduct(tau_j);
    VectorXd w;
    const int level = least_torque_split(hess, grad, base, target, cone_rows, loose_rows, true, w);
    wrenches.row(k) = w.transpose();
    torques.row(k) = (tau_j - joints * w).transpose();
    levels(k) = level;
    residual.row(k) = (target - base * w).transpose();
  }
}

}  // namespace balance
