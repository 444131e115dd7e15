// The parameters of the balance step: the C++ side of ik.balance_parameters.BalanceParameters.
//
// BALANCE_PARAMETERS lists the fields once, in the dataclass's order, with their C++ types; the
// struct below and its Python binding (module.cpp) are both expanded from it, and the binding
// exposes the list as BalanceParameters.field_names, which ik.native compares with the
// dataclass's fields before it uses the module. Meanings, units and shapes: the dataclass.
#pragma once

#include <Eigen/Core>

#define BALANCE_PARAMETERS(X)          \
  X(double, fps)                       \
  X(Eigen::Vector2i, sole_frames)      \
  X(Eigen::Matrix4d, sole_target_0)    \
  X(Eigen::Matrix4d, sole_target_1)    \
  X(double, sole_gain)                 \
  X(double, com_height_gain)           \
  X(double, com_height)                \
  X(double, posture_gain)              \
  X(double, base_gain)                 \
  X(Eigen::VectorXi, idx_q)            \
  X(Eigen::VectorXi, idx_v)            \
  X(Eigen::VectorXd, lower)            \
  X(Eigen::VectorXd, upper)            \
  X(Eigen::VectorXd, vmax)             \
  X(Eigen::VectorXd, weights)          \
  X(Eigen::MatrixXd, normals)          \
  X(Eigen::VectorXd, offsets)          \
  X(Eigen::MatrixXd, share_normals)    \
  X(Eigen::VectorXd, share_offsets)    \
  X(Eigen::MatrixXd, friction_rows)    \
  X(Eigen::MatrixXd, twist_rows)       \
  X(Eigen::VectorXi, torque_joints)    \
  X(Eigen::VectorXd, torque_limits)    \
  X(Eigen::VectorXd, joint_damping)    \
  X(Eigen::VectorXd, joint_friction)   \
  X(double, friction_speed)            \
  X(Eigen::VectorXi, contact_joints)   \
  X(Eigen::VectorXd, contact_torque_limits) \
  X(Eigen::MatrixXd, sole_cone_rows)   \
  X(Eigen::MatrixXd, split_rows)       \
  X(Eigen::MatrixXd, split_loose)      \
  X(Eigen::VectorXd, split_scale)      \
  X(double, split_regularisation)      \
  X(double, internal_wrench_scale)     \
  X(double, internal_wrench_weight)    \
  X(double, zmp_margin)                \
  X(int, zmp_iterations)               \
  X(bool, use_qp)                      \
  X(bool, sole_projection)             \
  X(Eigen::Vector2d, centre)           \
  X(double, gamma)                     \
  X(double, k_xi)                      \
  X(double, integral_limit)            \
  X(bool, variable_height)             \
  X(double, z_ground)                  \
  X(double, regularisation)            \
  X(double, relax_weight)              \
  X(double, pinv_damping)              \
  X(bool, qp_preconditioner)

namespace balance {

// Every number the step needs, filled from Python once (ik.native.balance_step.compiled_parameters).
struct BalanceParameters {
#define BALANCE_DECLARE_FIELD(type, name) type name{};
  BALANCE_PARAMETERS(BALANCE_DECLARE_FIELD)
#undef BALANCE_DECLARE_FIELD
};

}  // namespace balance
