// The ground wrench split between the soles and the joint torques of a trajectory
// (ik/contact_wrenches.py, ContactWrenchSplitter.split), compiled.
#pragma once

#include <pinocchio/multibody.hpp>

#include "common.hpp"

namespace balance {

// ik.contact_wrenches.least_torque_split: the wrenches w (6S,) minimising 1/2 w^T hess w + grad^T w with
// base w = target inside cone_rows, else inside loose_rows, else the closest split inside loose_rows
// (closest_fallback; without it the optimum without the cones); returns the level (2, 1, 0)
int least_torque_split(const MatrixXd& hess, const VectorXd& grad, const MatrixXd& base, const VectorXd& target,
                       const MatrixXd& cone_rows, const MatrixXd& loose_rows, bool closest_fallback, VectorXd& w);

// Per frame k of configurations (N, nq), velocities and accelerations (N, nv): the sole wrenches
// (N, 6S) [f, n] per sole at its frame's origin, in its frame (LOCAL); the joint torques (N, J) at the
// velocity indices idx_v (J,); the feasibility level (N,) (2 inside cone_rows, the cones with the CoP
// margin; 1 inside loose_rows only; 0 the closest split inside loose_rows) and the base rows left over
// (N, 6). cone_rows (M, 6S), loose_rows (M', 6S): the cones' block rows (rows @ w <= 0).
// inv_sq_torque_limits (J,): 1 / tau_max^2. regularisation: the wrenches' weight.
void split_contacts(const pinocchio::Model& model, const MatrixXd& configurations, const MatrixXd& velocities,
                    const MatrixXd& accelerations, const VectorXi& sole_frames, const VectorXi& idx_v,
                    const VectorXd& inv_sq_torque_limits, const MatrixXd& cone_rows, const MatrixXd& loose_rows,
                    double regularisation, MatrixXd& wrenches, MatrixXd& torques, VectorXi& levels,
                    MatrixXd& residual);

}  // namespace balance
