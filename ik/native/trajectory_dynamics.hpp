// The dynamics of a sampled configuration trajectory (ik/dynamics.py), compiled.
#pragma once

#include <pinocchio/multibody.hpp>

#include "common.hpp"

namespace balance {

// velocities v and accelerations acc (N, nv) of configurations (N, nq) sampled at fps
// (ik.dynamics.finite_difference_motion: central differences inside, one-sided at the ends)
void finite_differences(const pinocchio::Model& model, const MatrixXd& configurations, double fps, MatrixXd& v,
                        MatrixXd& acc);

// per frame: v, acc (N, nv), multibody ZMP (N, 2) m on z = z_ground, CoM (N, 3) m (ik.dynamics.trajectory_dynamics)
void trajectory_dynamics(const pinocchio::Model& model, const MatrixXd& configurations, double fps, double z_ground,
                         MatrixXd& v, MatrixXd& acc, MatrixXd& zmp, MatrixXd& com);

}  // namespace balance
