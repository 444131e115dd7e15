// A benchmark helper (retarget bench): the cost of the kinematics alone, without Python in the loop.

#include "kinematic_floor.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>

#include <chrono>

namespace balance {

double kinematic_floor(const pinocchio::Model& model, const MatrixXd& configurations, const VectorXi& frames) {
  pinocchio::Data data(model);
  MatrixXd jac = MatrixXd::Zero(6, model.nv);
  VectorXd q(model.nq);
  const auto start = std::chrono::steady_clock::now();
  double sink = 0.0;
  for (Eigen::Index k = 0; k < configurations.rows(); ++k) {
    q = configurations.row(k).transpose();
    pinocchio::computeJointJacobians(model, data, q);
    pinocchio::updateFramePlacements(model, data);
    sink += pinocchio::jacobianCenterOfMass(model, data, false)(0, 0);
    for (Eigen::Index f = 0; f < frames.size(); ++f) {
      jac.setZero();
      pinocchio::getFrameJacobian(model, data, frames(f), pinocchio::LOCAL, jac);
      sink += jac(0, 0);
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return sink == sink ? seconds : seconds;  // sink keeps the work from being optimised away
}

}  // namespace balance
