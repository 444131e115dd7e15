// The dynamics of a sampled configuration trajectory (ik/dynamics.py), compiled.

#include "trajectory_dynamics.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <stdexcept>

#include "wrench.hpp"

namespace balance {

void finite_differences(const pinocchio::Model& model, const MatrixXd& configurations, double fps, MatrixXd& v,
                        MatrixXd& acc) {
  if (configurations.cols() != model.nq) throw std::invalid_argument("configurations must have nq columns");
  const int n = static_cast<int>(configurations.rows());
  const double dt = 1.0 / fps;
  v = MatrixXd::Zero(n, model.nv);
  acc = MatrixXd::Zero(n, model.nv);
  if (n < 2) return;
  MatrixXd steps(n - 1, model.nv);
  for (int k = 0; k + 1 < n; ++k)
    steps.row(k) = (pinocchio::difference(model, VectorXd(configurations.row(k).transpose()),
                                          VectorXd(configurations.row(k + 1).transpose())) / dt).transpose();
  v.row(0) = steps.row(0);
  v.row(n - 1) = steps.row(n - 2);
  for (int k = 1; k + 1 < n; ++k) {
    v.row(k) = 0.5 * (steps.row(k - 1) + steps.row(k));
    acc.row(k) = (steps.row(k) - steps.row(k - 1)) / dt;
  }
  if (n > 2) {
    acc.row(0) = acc.row(1);
    acc.row(n - 1) = acc.row(n - 2);
  }
}

void trajectory_dynamics(const pinocchio::Model& model, const MatrixXd& configurations, double fps, double z_ground,
                         MatrixXd& v, MatrixXd& acc, MatrixXd& zmp, MatrixXd& com) {
  const int n = static_cast<int>(configurations.rows());
  if (configurations.cols() != model.nq) throw std::invalid_argument("configurations must have nq columns");
  if (n < 1) throw std::invalid_argument("an empty trajectory");
  pinocchio::Data data(model);
  finite_differences(model, configurations, fps, v, acc);
  zmp.resize(n, 2);
  com.resize(n, 3);
  for (int k = 0; k < n; ++k) {
    const VectorXd q = configurations.row(k).transpose();
    const Wrench w = contact_wrench(model, data, q, VectorXd(v.row(k).transpose()), VectorXd(acc.row(k).transpose()));
    zmp.row(k) = zmp_of(w, z_ground).transpose();
    com.row(k) = pinocchio::centerOfMass(model, data, q, false).transpose();
  }
}

}  // namespace balance
