// The loaded joints' torque rows of the balance QP (ik/contact_torque_limit.py), compiled.

#include "contact_torque_limit.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>

#include "contact_split.hpp"

namespace balance {

SoleJacobians sole_jacobians(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q,
                             const BalanceParameters& p) {
  const Eigen::Index s = p.sole_frames.size(), nw = 6 * s, nj = p.idx_v.size();
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  SoleJacobians out;
  out.stacked.resize(model.nv, nw);
  pinocchio::Data::Matrix6x frame_jac(6, model.nv);
  for (Eigen::Index i = 0; i < s; ++i) {
    frame_jac.setZero();
    pinocchio::getFrameJacobian(model, data, static_cast<pinocchio::FrameIndex>(p.sole_frames(i)), pinocchio::LOCAL,
                                frame_jac);
    out.stacked.middleCols(6 * i, 6) = frame_jac.transpose();
  }
  const MatrixXd base = out.stacked.topRows(6);
  const MatrixXd gram = base * base.transpose();
  out.particular = base.transpose() * gram.inverse();
  out.null = p.internal_wrench_scale * (MatrixXd::Identity(nw, nw) - out.particular * base);
  out.split_joints.resize(nj, nw);
  for (Eigen::Index j = 0; j < nj; ++j) out.split_joints.row(j) = out.stacked.row(p.idx_v(j));
  out.split_hess = out.split_joints.transpose() * p.split_scale.asDiagonal() * out.split_joints;
  out.split_hess.diagonal().array() += p.split_regularisation;
  return out;
}

Constraint contact_torque_constraint(const BalanceParameters& p, const SoleJacobians& soles, const MatrixXd& slope,
                                     const VectorXd& constant, const VectorXd& offset, const VectorXd& v_prev,
                                     const VectorXd& v_guess) {
  const Eigen::Index c = p.contact_joints.size(), nv = slope.cols(), nw = soles.null.cols();
  const MatrixXd base_slope = slope.topRows(6);
  const VectorXd base_const = constant.head(6) + base_slope * offset;
  MatrixXd joint_slope = slope.bottomRows(c);
  VectorXd joint_const(c);
  for (Eigen::Index i = 0; i < c; ++i) {
    const int j = p.contact_joints(i);
    const double d = p.joint_damping(j), f = p.joint_friction(j);
    joint_slope(i, j) += 0.5 * d;
    joint_const(i) = constant(6 + i) + 0.5 * d * v_prev(j) + f * std::tanh(0.5 * (v_prev(j) + v_guess(j)) / p.friction_speed);
  }
  joint_const += joint_slope * offset;
  const MatrixXd wrench_slope = soles.particular * base_slope;  // (6S, nv)
  const VectorXd wrench_const = soles.particular * base_const;
  MatrixXd loaded(c, nw);
  for (Eigen::Index i = 0; i < c; ++i) loaded.row(i) = soles.stacked.row(p.contact_joints(i));
  const Eigen::Index m = p.sole_cone_rows.rows();
  Constraint out{MatrixXd(m + 2 * c, nv + nw), VectorXd(m + 2 * c)};
  out.G.topLeftCorner(m, nv) = p.sole_cone_rows * wrench_slope;
  out.G.topRightCorner(m, nw) = p.sole_cone_rows * soles.null;
  out.h.head(m) = -p.sole_cone_rows * wrench_const;
  MatrixXd torque_g(c, nv + nw);
  torque_g.leftCols(nv) = joint_slope - loaded * wrench_slope;
  torque_g.rightCols(nw) = -loaded * soles.null;
  const VectorXd torque_k = joint_const - loaded * wrench_const;
  out.G.middleRows(m, c) = torque_g;
  out.G.bottomRows(c) = -torque_g;
  out.h.segment(m, c) = p.contact_torque_limits - torque_k;
  out.h.tail(c) = p.contact_torque_limits + torque_k;
  return out;
}

double contact_torque_excess(const BalanceParameters& p, const SoleJacobians& soles, const VectorXd& rigid,
                             const VectorXd& motor) {
  const Eigen::Index nj = p.idx_v.size();
  VectorXd scaled(nj);
  for (Eigen::Index j = 0; j < nj; ++j) scaled(j) = p.split_scale(j) * rigid(p.idx_v(j));
  const VectorXd grad = -soles.split_joints.transpose() * scaled;
  VectorXd w;
  // where the soles cannot supply the base wrench at all, the split without the cones
  least_torque_split(soles.split_hess, grad, soles.stacked.topRows(6), rigid.head(6), p.split_rows, p.split_loose,
                     false, w);
  double worst = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < p.contact_joints.size(); ++i) {
    const int j = p.contact_joints(i);
    const double tau = motor(j) - soles.stacked.row(j).dot(w);
    worst = std::max(worst, std::abs(tau) / p.contact_torque_limits(i));
  }
  return worst - 1.0;
}

}  // namespace balance
