// The Python module ik.native._balance_native: Boost.Python and eigenpy, the same binding stack as
// Pinocchio's own Python module, so a pinocchio.Model built in Python is passed in as is. Its Python
// face is ik/native/balance_step.py.

#include <pinocchio/multibody.hpp>

#include <proxsuite/config.hpp>

#include <eigenpy/eigenpy.hpp>
#include <boost/python.hpp>

#include "balance_core.hpp"
#include "balance_parameters.hpp"
#include "contact_split.hpp"
#include "kinematic_floor.hpp"
#include "trajectory_dynamics.hpp"

namespace bp = boost::python;
using namespace balance;

namespace {

VectorXd step_with_base(BalanceCore& core, const VectorXd& target, const VectorXd& velocity,
                        const Eigen::Matrix3d& base) {
  return core.step(target, velocity, &base);
}

VectorXd step_without_base(BalanceCore& core, const VectorXd& target, const VectorXd& velocity) {
  return core.step(target, velocity, nullptr);
}

bp::tuple run_block(BalanceCore& core, const MatrixXd& targets, const MatrixXd& velocities,
                    const MatrixXd& orientations) {
  const TrackedFrames out = core.run(targets, velocities, orientations);
  return bp::make_tuple(out.configurations, out.com, out.zmp_reference);
}

bp::tuple finite_difference_motion(const pinocchio::Model& model, const MatrixXd& configurations, double fps) {
  MatrixXd v, acc;
  finite_differences(model, configurations, fps, v, acc);
  return bp::make_tuple(v, acc);
}

bp::tuple trajectory_dynamics_tuple(const pinocchio::Model& model, const MatrixXd& configurations, double fps,
                                    double z_ground) {
  MatrixXd v, acc, zmp, com;
  trajectory_dynamics(model, configurations, fps, z_ground, v, acc, zmp, com);
  return bp::make_tuple(v, acc, zmp, com);
}

bp::tuple split_contacts_tuple(const pinocchio::Model& model, const MatrixXd& configurations,
                                const MatrixXd& velocities, const MatrixXd& accelerations, const VectorXi& sole_frames,
                                const VectorXi& idx_v, const VectorXd& inv_sq_torque_limits, const MatrixXd& cone_rows,
                                const MatrixXd& loose_rows, double regularisation) {
  MatrixXd wrenches, torques, residual;
  VectorXi levels;
  split_contacts(model, configurations, velocities, accelerations, sole_frames, idx_v, inv_sq_torque_limits,
                 cone_rows, loose_rows, regularisation, wrenches, torques, levels, residual);
  return bp::make_tuple(wrenches, torques, levels, residual);
}

void bind_balance_parameters() {
  bp::class_<BalanceParameters> cls("BalanceParameters",
                                    "Every number the compiled balance step needs: the fields of "
                                    "ik.balance_parameters.BalanceParameters.");
  bp::list names;
#define BALANCE_BIND_FIELD(type, name)                    \
  cls.def_readwrite(#name, &BalanceParameters::name); \
  names.append(#name);
  BALANCE_PARAMETERS(BALANCE_BIND_FIELD)
#undef BALANCE_BIND_FIELD
  cls.attr("field_names") = bp::tuple(names);
}

void bind_balance_core() {
  bp::class_<BalanceCore, boost::noncopyable>(
      "BalanceCore", "The balanced two-task IK step (ik.balance_step.PythonBalanceStep.step) in C++.",
      bp::init<const pinocchio::Model&, const BalanceParameters&, const VectorXd&, const Eigen::Matrix3d&>(
          bp::args("self", "model", "params", "q_start", "base_orientation")))
      .def("step", &step_with_base, bp::args("self", "joint_target", "joint_velocity", "base_orientation"))
      .def("step", &step_without_base, bp::args("self", "joint_target", "joint_velocity"))
      .def("run", &run_block, bp::args("self", "targets", "velocities", "orientations"),
           "Frames 1..N-1 from targets (N, J), velocities (N, J), orientations (3N, 3) or (0, 3); "
           "returns (configurations (N, nq), com (N, 3), zmp_reference (N, 2)).")
      .add_property("q", &BalanceCore::q)
      .add_property("com", &BalanceCore::com)
      .add_property("zmp_ref", &BalanceCore::zmp_ref)
      .add_property("integral", &BalanceCore::integral)
      .add_property("relaxed_frames", &BalanceCore::relaxed_frames)
      .add_property("margin_shortfalls", &BalanceCore::margin_shortfalls)
      .add_property("loaded_frames", &BalanceCore::loaded_frames)
      .add_property("history", &BalanceCore::history);
}

}  // namespace

BOOST_PYTHON_MODULE(_balance_native) {
  eigenpy::enableEigenPy();
  eigenpy::enableEigenPySpecific<Eigen::Vector2i>();
  eigenpy::enableEigenPySpecific<Eigen::Matrix4d>();
  bind_balance_parameters();
  bind_balance_core();
  bp::scope().attr("pinocchio_version") = PINOCCHIO_VERSION;
  bp::scope().attr("eigenpy_version") = EIGENPY_VERSION;
  bp::scope().attr("proxsuite_version") = PROXSUITE_VERSION;
  bp::def("kinematic_floor", &kinematic_floor, bp::args("model", "configurations", "frames"),
          "Seconds for FK + joint Jacobians + CoM Jacobian + the frames' Jacobians over the configurations.");
  bp::def("finite_difference_motion", &finite_difference_motion, bp::args("model", "configurations", "fps"),
          "(v (N, nv), a (N, nv)) of configurations (N, nq) sampled at fps.");
  bp::def("trajectory_dynamics", &trajectory_dynamics_tuple, bp::args("model", "configurations", "fps", "z_ground"),
          "(v (N, nv), a (N, nv), zmp (N, 2), com (N, 3)) of configurations (N, nq) sampled at fps.");
  bp::def("split_contacts", &split_contacts_tuple,
          bp::args("model", "configurations", "velocities", "accelerations", "sole_frames", "idx_v",
                   "inv_sq_torque_limits", "cone_rows", "loose_rows", "regularisation"),
          "The ground wrench split between the soles (ik.contact_wrenches.ContactWrenchSplitter.split) of every "
          "frame: (wrenches (N, 6S), torques (N, J), levels (N,), residual (N, 6)).");
}
