// Types and small helpers shared by the sources of the compiled balance step.
//
// Frames and units follow the Python reference (ik/balance_step.py): world frame z up, ground z = 0;
// the model's velocity v (nv,) is the free flyer's linear and angular velocity in the base frame
// followed by joint rates; lengths m, angles rad, times s. Wrenches [f, n] are expressed at the world
// origin (N, N m).
#pragma once

#include <pinocchio/spatial.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace balance {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Eigen::VectorXi;
using Wrench = Eigen::Matrix<double, 6, 1>;

constexpr double kGravity = 9.81;  // m/s^2
constexpr double kFree = 1e6;      // a bound beyond this counts as none (proxsuite takes finite bounds)

// a homogeneous placement (4, 4) as an SE3
inline pinocchio::SE3 se3_of(const Eigen::Matrix4d& m) {
  return pinocchio::SE3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

// the base orientation (world) of configuration q: its quaternion x, y, z, w at q(3..6)
inline Eigen::Matrix3d base_rotation(const VectorXd& q) {
  return Eigen::Quaterniond(q(6), q(3), q(4), q(5)).toRotationMatrix();
}

}  // namespace balance
