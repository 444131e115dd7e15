// The ground wrench of a motion (stabiliser/zmp.py): exact (RNEA), its ZMP, and linearised in v.
#pragma once

#include <pinocchio/multibody.hpp>

#include "common.hpp"

namespace balance {

// ground wrench [f, n] at the world origin for motion (q, v, a) (stabiliser.zmp.contact_wrench)
Wrench contact_wrench(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q, const VectorXd& v,
                      const VectorXd& a);

// the ZMP (x, y) of a wrench on the ground plane z = z_ground (stabiliser.zmp.zmp_from_wrench)
inline Eigen::Vector2d zmp_of(const Wrench& w, double z_ground) {
  return Eigen::Vector2d((z_ground * w(0) - w(4)) / w(2), (w(3) + z_ground * w(1)) / w(2));
}

// stabiliser.zmp.linearised_wrench: the wrench of the frame at q as w_lin v + w0 (w_lin (6, nv), w0 (6,)),
// linearised about v_guess; v_prev led into q, dt is the frame period; the torques of the velocity
// indices torque_joints (T,) likewise, t_lin v + t0 (t_lin (T, nv), t0 (T,); untouched for T = 0)
void linearised_wrench(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q, const VectorXd& v_prev,
                       const VectorXd& v_guess, double dt, const Eigen::VectorXi& torque_joints, MatrixXd& w_lin,
                       VectorXd& w0, MatrixXd& t_lin, VectorXd& t0);

}  // namespace balance
