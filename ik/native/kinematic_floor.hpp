// A benchmark helper (retarget bench): the cost of the kinematics alone, without Python in the loop.
#pragma once

#include <pinocchio/multibody.hpp>

#include "common.hpp"

namespace balance {

// per configuration (N, nq): forward kinematics with all joint Jacobians, frame placements, the CoM
// Jacobian and the given frames' Jacobians (LOCAL); returns the seconds spent
double kinematic_floor(const pinocchio::Model& model, const MatrixXd& configurations, const VectorXi& frames);

}  // namespace balance
