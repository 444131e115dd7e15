// The torques of the joints the contacts load, bounded with the soles' wrenches as QP variables
// (ik/contact_torque_limit.py, ContactTorqueLimit): the rows on x = [v, z] and the realised excess.
#pragma once

#include <pinocchio/multibody.hpp>

#include "balance_parameters.hpp"
#include "common.hpp"
#include "limits.hpp"

namespace balance {

// one configuration's sole Jacobians (ik.contact_torque_limit.SoleJacobians): stacked (nv, 6S) the
// soles' LOCAL Jacobians transposed side by side; particular (6S, 6) B^T (B B^T)^-1 of the base rows B;
// null (6S, 6S) internal_wrench_scale (I - particular B); split_joints (J, 6S) the actuated joints' rows
// of stacked; split_hess (6S, 6S) the split's Hessian
struct SoleJacobians {
  MatrixXd stacked, particular, null, split_joints, split_hess;
};

// ContactTorqueLimit.jacobians at configuration q (nq,)
SoleJacobians sole_jacobians(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q,
                             const BalanceParameters& p);

// ContactTorqueLimit.compute_constraint: the soles' cones and the loaded joints' motor torques on
// x = [v, z]; slope (6 + C, nv), constant (6 + C,) the inverse dynamics' base rows then the loaded
// joints' rows linearised in v
Constraint contact_torque_constraint(const BalanceParameters& p, const SoleJacobians& soles, const MatrixXd& slope,
                                     const VectorXd& constant, const VectorXd& offset, const VectorXd& v_prev,
                                     const VectorXd& v_guess);

// ContactTorqueLimit.excess: max |motor torque| / limit - 1 of the loaded joints with the least-torque
// split of the inverse dynamics rigid (nv,); motor (nv,) the same plus the joints' friction
double contact_torque_excess(const BalanceParameters& p, const SoleJacobians& soles, const VectorXd& rigid,
                             const VectorXd& motor);

}  // namespace balance
