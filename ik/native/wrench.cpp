// The ground wrench of a motion (stabiliser/zmp.py).

#include "wrench.hpp"

#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace balance {

Wrench contact_wrench(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q, const VectorXd& v,
                      const VectorXd& a) {
  const VectorXd& tau = pinocchio::rnea(model, data, q, v, a);
  pinocchio::Force f(Wrench(tau.head<6>()));
  pinocchio::Force world = data.liMi[1].act(f);  // root joint: liMi is its world placement
  Wrench out;
  out << world.linear(), world.angular();
  return out;
}

void linearised_wrench(const pinocchio::Model& model, pinocchio::Data& data, const VectorXd& q, const VectorXd& v_prev,
                       const VectorXd& v_guess, double dt, const Eigen::VectorXi& torque_joints, MatrixXd& w_lin,
                       VectorXd& w0, MatrixXd& t_lin, VectorXd& t0) {
  const VectorXd v_c = 0.5 * (v_prev + v_guess);
  const VectorXd a_g = (v_guess - v_prev) / dt;
  pinocchio::computeRNEADerivatives(model, data, q, v_c, a_g);
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  MatrixXd slope = 0.5 * data.dtau_dv.topRows(6) + data.M.topRows(6) / dt;
  const Eigen::Index t = torque_joints.size();
  if (t > 0) {
    t_lin.resize(t, model.nv);
    for (Eigen::Index i = 0; i < t; ++i)
      t_lin.row(i) = 0.5 * data.dtau_dv.row(torque_joints(i)) + data.M.row(torque_joints(i)) / dt;
  }
  const VectorXd& tau_all = pinocchio::rnea(model, data, q, v_c, a_g);
  const Wrench tau_g = tau_all.head<6>();
  if (t > 0) {
    t0.resize(t);
    for (Eigen::Index i = 0; i < t; ++i) t0(i) = tau_all(torque_joints(i));
    t0 -= t_lin * v_guess;
  }
  const Eigen::Matrix3d rot = base_rotation(q);
  const Eigen::Vector3d pos = q.head<3>();
  Eigen::Matrix3d skew;
  skew << 0.0, -pos(2), pos(1), pos(2), 0.0, -pos(0), -pos(1), pos(0), 0.0;
  Eigen::Matrix<double, 6, 6> to_world = Eigen::Matrix<double, 6, 6>::Zero();
  to_world.topLeftCorner<3, 3>() = rot;
  to_world.bottomRightCorner<3, 3>() = rot;
  to_world.bottomLeftCorner<3, 3>() = skew * rot;
  w_lin = to_world * slope;
  w0 = to_world * (tau_g - slope * v_guess);
}

}  // namespace balance
