// Balanced tracking, one frame at a time, in C++: the same algorithm as ik/balance.py
// (BalanceTracker.step), so a clip converts without Python work per frame.
//
// Frames and units follow the Python reference: world frame z up, ground z = 0; the model's velocity
// v (nv,) is the free flyer's linear and angular velocity in the base frame followed by joint rates;
// lengths m, angles rad, times s. Wrenches [f, n] are expressed at the world origin (N, N m).
//
// Exposed to Python (module ik._balance_native) with Boost.Python and eigenpy, the same binding stack
// as Pinocchio's own Python module, so a pinocchio.Model built in Python is passed in as is.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial.hpp>

#include <proxsuite/proxqp/dense/dense.hpp>

#include <eigenpy/eigenpy.hpp>
#include <boost/python.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <stdexcept>
#include <vector>

namespace bp = boost::python;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Eigen::VectorXi;

namespace {

using MatRef = Eigen::Ref<const MatrixXd>;
using VecRef = Eigen::Ref<const VectorXd>;

std::optional<MatRef> ref_of(const std::optional<MatrixXd>& m) {
  if (!m) return std::nullopt;
  return MatRef(*m);
}
std::optional<VecRef> ref_of(const std::optional<VectorXd>& v) {
  if (!v) return std::nullopt;
  return VecRef(*v);
}

constexpr double kGravity = 9.81;
constexpr double kBig = 1e6;

// Every number the step needs, filled from Python (ik.balance.BalanceTracker) once.
struct BalanceParams {
  double fps = 100.0;
  Eigen::Vector2i sole_frames = Eigen::Vector2i::Zero();
  Eigen::Matrix4d sole_target_0 = Eigen::Matrix4d::Identity();  // homogeneous placements (world)
  Eigen::Matrix4d sole_target_1 = Eigen::Matrix4d::Identity();
  double sole_gain = 100.0;       // 1/s (already multiplied by fps)
  double com_height_gain = 5.0;   // 1/s
  double com_height = 0.8;        // m, held
  double posture_gain = 10.0;     // 1/s
  double base_gain = 4.0;         // 1/s
  VectorXi idx_q, idx_v;          // (J,) actuated joints in q and v
  VectorXd lower, upper, vmax;    // (J,) rad, rad, rad/s
  VectorXd weights;               // (nv,) imitation weights
  MatrixXd normals;               // (K, 2) support polygon half-planes: normals p <= offsets
  VectorXd offsets;               // (K,)
  MatrixXd share_normals;         // (L, 2) load-sharing half-planes (L may be 0)
  VectorXd share_offsets;         // (L,)
  MatrixXd friction_rows;         // (6, 6) or (0, 6)
  MatrixXd twist_rows;            // (6, 6) tried first, or (0, 6)
  double zmp_margin = 0.025;      // m
  int zmp_iterations = 8;
  bool use_qp = true;             // false: the pseudo-inverse solver
  bool sole_projection = true;
  // stabiliser (stabiliser/lipm.py)
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double gamma = 0.5, k_xi = 4.0, integral_limit = 0.05;
  bool variable_height = false;
  double z_ground = 0.0;
  // solvers (ik/solvers.py)
  double regularisation = 1e-6, relax_weight = 1e4, pinv_damping = 1e-6;
  bool qp_preconditioner = true;  // proxsuite's Ruiz equilibration
};

struct Solution {
  VectorXd v;
  bool relaxed = false;
};

// one candidate step: ZMP margin shortfall (m), friction excess, configuration, solution, margin (m)
struct Step {
  double short_by = 0.0, slide_by = 0.0;
  VectorXd q;
  Solution result;
  double actual = 0.0;
  // (relaxed, shortfall, friction excess) compared lexicographically, as the Python tuples are
  bool better_than(const Step& o) const {
    if (result.relaxed != o.result.relaxed) return !result.relaxed;
    if (short_by != o.short_by) return short_by < o.short_by;
    return slide_by < o.slide_by;
  }
};

pinocchio::SE3 se3_of(const Eigen::Matrix4d& m) {
  return pinocchio::SE3(Eigen::Matrix3d(m.topLeftCorner<3, 3>()), Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

// W^-1-free damped pseudo-inverse applied to rhs (ik.solvers.damped_solve without weights).
VectorXd damped_solve(const MatrixXd& a, const VectorXd& rhs, double damping, double threshold = 1e-3) {
  MatrixXd gram = a * a.transpose();
  double lam2 = damping * damping;
  Eigen::SelfAdjointEigenSolver<MatrixXd> eig(gram, Eigen::EigenvaluesOnly);
  const double smin2 = eig.eigenvalues()(0);
  if (smin2 < threshold * threshold) lam2 += (1.0 - std::max(smin2, 0.0) / (threshold * threshold)) * 1e-4;
  gram.diagonal().array() += lam2;
  Eigen::LLT<MatrixXd> llt(gram);
  return a.transpose() * llt.solve(rhs);
}

class BalanceCore {
 public:
  BalanceCore(const pinocchio::Model& model, const BalanceParams& params, const VectorXd& q_start,
              const Eigen::Matrix3d& base_orientation)
      : model_(model), p_(params), kin_(model), dyn_(model), base_target_(base_orientation) {
    const int nv = model_.nv;
    if (q_start.size() != model_.nq) throw std::invalid_argument("q_start has the wrong size");
    if (p_.weights.size() != nv) throw std::invalid_argument("weights must have nv entries");
    const int nj = static_cast<int>(p_.idx_q.size());
    if (p_.idx_v.size() != nj || p_.lower.size() != nj || p_.upper.size() != nj || p_.vmax.size() != nj)
      throw std::invalid_argument("joint arrays disagree in size");
    dt_ = 1.0 / p_.fps;
    sole_targets_[0] = se3_of(p_.sole_target_0);
    sole_targets_[1] = se3_of(p_.sole_target_1);
    zmp_ref_ = p_.centre;
    integral_.setZero();
    if (p_.twist_rows.cols() != 6) p_.twist_rows.resize(0, 6);
    if (p_.friction_rows.cols() != 6) p_.friction_rows.resize(0, 6);
    active_rows_ = &p_.friction_rows;
    jac_sole_.assign(2, MatrixXd::Zero(6, nv));
    update(q_start);
    history_.push_back(q_);
    com_history_.push_back(com_);
  }

  // One frame (ik.balance.BalanceTracker.step): imitate joint_target (J,) with feedforward
  // joint_velocity (J,); base_orientation (3, 3) world reference when has_base.
  VectorXd step(const VectorXd& joint_target, const VectorXd& joint_velocity, const Eigen::Matrix3d* base_orientation) {
    const int nv = model_.nv;
    const int nj = static_cast<int>(p_.idx_q.size());
    if (joint_target.size() != nj || joint_velocity.size() != nj)
      throw std::invalid_argument("joint target/velocity must have J entries");
    const double fps = p_.fps, dt = dt_;
    Eigen::Vector3d com = com_;
    Eigen::Vector3d com_vel = Eigen::Vector3d::Zero();
    if (com_history_.size() > 1) com_vel = (com - com_history_[com_history_.size() - 2]) * fps;
    std::optional<Eigen::Vector2d> zmp_measured;
    if (history_.size() == 3) {
      VectorXd s0 = pinocchio::difference(model_, history_[0], history_[1]) / dt;
      VectorXd s1 = pinocchio::difference(model_, history_[1], history_[2]) / dt;
      VectorXd v1 = 0.5 * (s0 + s1), a1 = (s1 - s0) / dt;
      zmp_measured = zmp_of(contact_wrench(history_[1], v1, a1));
    }
    Eigen::Vector2d v_com_xy = lipm_step(com, com_vel, zmp_measured);

    // primary task: CoM velocity and both soles stationary
    const int m = 15;
    MatrixXd a(m, nv);
    VectorXd b(m);
    a.topRows(3) = jcom_;
    b.head<3>() << v_com_xy(0), v_com_xy(1), p_.com_height_gain * (p_.com_height - com(2));
    for (int s = 0; s < 2; ++s) {
      a.middleRows(3 + 6 * s, 6) = jac_sole_[s];
      b.segment<6>(3 + 6 * s) = -p_.sole_gain * sole_error(s);
    }
    // secondary task: posture imitation with feedforward, base orientation
    if (base_orientation != nullptr) base_target_ = *base_orientation;
    VectorXd v_sec = VectorXd::Zero(nv);
    for (int j = 0; j < nj; ++j)
      v_sec(p_.idx_v(j)) = joint_velocity(j) - p_.posture_gain * (q_(p_.idx_q(j)) - joint_target(j));
    v_sec.segment<3>(3) = -p_.base_gain * pinocchio::log3(Eigen::Matrix3d(base_target_.transpose() * base_rotation(q_)));

    VectorXd lower = VectorXd::Constant(nv, -std::numeric_limits<double>::infinity());
    VectorXd upper = VectorXd::Constant(nv, std::numeric_limits<double>::infinity());
    const double edge = 1e-3;
    for (int j = 0; j < nj; ++j) {
      const double qj = q_(p_.idx_q(j));
      const int iv = p_.idx_v(j);
      lower(iv) = std::max(-p_.vmax(j), (p_.lower(j) + edge - qj) * fps);
      upper(iv) = std::min(p_.vmax(j), (p_.upper(j) - edge - qj) * fps);
      if (lower(iv) > upper(iv)) lower(iv) = upper(iv) = 0.0;
    }
    VectorXd v_prev = VectorXd::Zero(nv);
    if (history_.size() > 1)
      v_prev = pinocchio::difference(model_, history_[history_.size() - 2], history_.back()) * fps;

    const bool use_zmp = p_.use_qp && p_.zmp_margin > 0;
    const VectorXd q_now = q_;
    Step best;
    // first with the twist bound, then (where it cannot be met) with the lever between the feet
    const bool two = use_zmp && p_.twist_rows.rows() > 0;
    const Probe probe = use_zmp ? probe_step(a, b, v_sec, lower, upper, q_now, v_prev) : Probe();
    for (int variant = two ? 0 : 1; variant < 2; ++variant) {
      active_rows_ = variant == 0 ? &p_.twist_rows : &p_.friction_rows;
      best = frame(a, b, v_sec, lower, upper, q_now, v_prev, use_zmp, variant == 1, probe);
      if (!use_zmp || (!best.result.relaxed && best.short_by <= 1e-3 && best.slide_by <= 1e-3)) break;
    }
    const VectorXd q = best.q;
    const Solution result = best.result;
    if (use_zmp && best.actual < p_.zmp_margin - 1e-3) ++margin_shortfalls_;
    relaxed_frames_ += result.relaxed ? 1 : 0;
    update(q);
    history_.push_back(q_);
    com_history_.push_back(com_);
    if (history_.size() > 3) {
      history_.pop_front();
      com_history_.pop_front();
    }
    return q_;
  }

  // A clip (ik.balance.track's loop): frame k+1 from targets[k], velocities[k+1], orientations[k+1].
  bp::tuple run(const MatrixXd& targets, const MatrixXd& velocities, const MatrixXd& orientations) {
    const int n = static_cast<int>(targets.rows());
    const bool has_base = orientations.rows() > 0;
    if (velocities.rows() != n || (has_base && orientations.rows() != 3 * n))
      throw std::invalid_argument("targets, velocities and orientations disagree in length");
    MatrixXd qs(n, model_.nq), coms(n, 3), zmp_ref(n, 2);
    qs.row(0) = q_.transpose();
    coms.row(0) = com_.transpose();
    zmp_ref.row(0) = zmp_ref_.transpose();
    for (int k = 0; k + 1 < n; ++k) {
      Eigen::Matrix3d rot;
      if (has_base) rot = orientations.middleRows(3 * (k + 1), 3);
      VectorXd target = targets.row(k).transpose(), velocity = velocities.row(k + 1).transpose();
      qs.row(k + 1) = step(target, velocity, has_base ? &rot : nullptr).transpose();
      coms.row(k + 1) = com_.transpose();
      zmp_ref.row(k + 1) = zmp_ref_.transpose();
    }
    return bp::make_tuple(qs, coms, zmp_ref);
  }

  VectorXd q() const { return q_; }
  Eigen::Vector3d com() const { return com_; }
  Eigen::Vector2d zmp_ref() const { return zmp_ref_; }
  Eigen::Vector2d integral() const { return integral_; }
  int relaxed_frames() const { return relaxed_frames_; }
  int margin_shortfalls() const { return margin_shortfalls_; }
  MatrixXd history() const {
    MatrixXd out(history_.size(), model_.nq);
    for (size_t i = 0; i < history_.size(); ++i) out.row(i) = history_[i].transpose();
    return out;
  }

 private:
  static Eigen::Matrix3d base_rotation(const VectorXd& q) {
    return Eigen::Quaterniond(q(6), q(3), q(4), q(5)).toRotationMatrix();
  }

  // kinematics of q (ik.tasks.Configuration.update)
  void update(const VectorXd& q) {
    q_ = q;
    pinocchio::computeJointJacobians(model_, kin_, q_);
    pinocchio::updateFramePlacements(model_, kin_);
    jcom_ = pinocchio::jacobianCenterOfMass(model_, kin_, false);
    com_ = kin_.com[0];
    for (int s = 0; s < 2; ++s) {
      jac_sole_[s].setZero();
      pinocchio::getFrameJacobian(model_, kin_, p_.sole_frames(s), pinocchio::LOCAL, jac_sole_[s]);
    }
  }

  Eigen::Matrix<double, 6, 1> sole_error(int s) const {
    return pinocchio::log6(sole_targets_[s].actInv(kin_.oMf[p_.sole_frames(s)])).toVector();
  }

  // one minimal-norm Gauss-Newton step on the sole errors, joints clamped (ik.balance._project_soles)
  VectorXd project_soles() {
    Eigen::Matrix<double, 12, 1> err;
    err.head<6>() = sole_error(0);
    err.tail<6>() = sole_error(1);
    if (err.cwiseAbs().maxCoeff() < 1e-10) return q_;
    MatrixXd jac(12, model_.nv);
    jac.topRows(6) = jac_sole_[0];
    jac.bottomRows(6) = jac_sole_[1];
    VectorXd step = -damped_solve(jac, err, 1e-9);
    VectorXd q = pinocchio::integrate(model_, q_, step);
    for (int j = 0; j < p_.idx_q.size(); ++j) {
      const int i = p_.idx_q(j);
      q(i) = std::min(std::max(q(i), p_.lower(j)), p_.upper(j));
    }
    return q;
  }

  // stabiliser.lipm.LipmController.step (CoM vertical acceleration taken as 0)
  Eigen::Vector2d lipm_step(const Eigen::Vector3d& com, const Eigen::Vector3d& com_vel,
                            const std::optional<Eigen::Vector2d>& zmp_measured) {
    const double w2 = p_.variable_height ? kGravity / std::max(com(2) - p_.z_ground, 1e-3) : kGravity / p_.com_height;
    const double omega = std::sqrt(w2);
    if (zmp_measured && p_.gamma > 0) {
      integral_ += p_.gamma * (p_.centre - *zmp_measured) * dt_;
      integral_ = integral_.cwiseMax(-p_.integral_limit).cwiseMin(p_.integral_limit);
    }
    const Eigen::Vector2d target = p_.centre + integral_;
    const Eigen::Vector2d xi = com.head<2>() + com_vel.head<2>() / omega;
    zmp_ref_ = xi + (p_.k_xi / omega) * (xi - target);
    const Eigen::Vector2d acc = w2 * (com.head<2>() - zmp_ref_);
    return com_vel.head<2>() + acc * dt_;
  }

  // ground wrench [f, n] at the world origin for motion (q, v, a) (stabiliser.zmp.contact_wrench)
  Eigen::Matrix<double, 6, 1> contact_wrench(const VectorXd& q, const VectorXd& v, const VectorXd& a) {
    const VectorXd& tau = pinocchio::rnea(model_, dyn_, q, v, a);
    pinocchio::Force f(Eigen::Matrix<double, 6, 1>(tau.head<6>()));
    pinocchio::Force world = dyn_.liMi[1].act(f);
    Eigen::Matrix<double, 6, 1> out;
    out << world.linear(), world.angular();
    return out;
  }

  Eigen::Vector2d zmp_of(const Eigen::Matrix<double, 6, 1>& w) const {
    const double zg = p_.z_ground;
    return Eigen::Vector2d((zg * w(0) - w(4)) / w(2), (w(3) + zg * w(1)) / w(2));
  }

  // stabiliser.zmp.linearised_wrench: wrench = W v + w0 about v_guess
  void linearised_wrench(const VectorXd& q, const VectorXd& v_prev, const VectorXd& v_g, MatrixXd& w, VectorXd& w0) {
    const VectorXd v_c = 0.5 * (v_prev + v_g);
    const VectorXd a_g = (v_g - v_prev) / dt_;
    pinocchio::computeRNEADerivatives(model_, dyn_, q, v_c, a_g);
    dyn_.M.triangularView<Eigen::StrictlyLower>() = dyn_.M.transpose().triangularView<Eigen::StrictlyLower>();
    MatrixXd slope = 0.5 * dyn_.dtau_dv.topRows(6) + dyn_.M.topRows(6) / dt_;
    const Eigen::Matrix<double, 6, 1> tau_g = pinocchio::rnea(model_, dyn_, q, v_c, a_g).head<6>();
    const Eigen::Matrix3d rot = base_rotation(q);
    const Eigen::Vector3d pos = q.head<3>();
    Eigen::Matrix3d skew;
    skew << 0.0, -pos(2), pos(1), pos(2), 0.0, -pos(0), -pos(1), pos(0), 0.0;
    Eigen::Matrix<double, 6, 6> to_world = Eigen::Matrix<double, 6, 6>::Zero();
    to_world.topLeftCorner<3, 3>() = rot;
    to_world.bottomRightCorner<3, 3>() = rot;
    to_world.bottomLeftCorner<3, 3>() = skew * rot;
    w = to_world * slope;
    w0 = to_world * (tau_g - slope * v_g);
  }

  // the equality-constrained step inside the bounds, its configuration and realised wrench
  // (BalanceTracker._probe); computed once per frame
  struct Probe {
    bool ok = false;
    VectorXd v, q;
    Eigen::Matrix<double, 6, 1> wrench;
  };

  Probe probe_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const VectorXd& lower,
                   const VectorXd& upper, const VectorXd& q_now, const VectorXd& v_prev) {
    Probe pr;
    if (!equality_step(a, b, v_sec, lower, upper, pr.v)) return pr;
    VectorXd q = pinocchio::integrate(model_, q_now, VectorXd(pr.v * dt_));
    if (p_.sole_projection) {
      update(q);
      q = project_soles();
    }
    pr.q = q;
    pr.wrench = realised_wrench(q_now, q, v_prev);
    pr.ok = true;
    return pr;
  }

  // this frame's step with the active rows: probe, sequential QP, coasting (BalanceTracker._frame)
  Step frame(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const VectorXd& lower,
             const VectorXd& upper, const VectorXd& q_now, const VectorXd& v_prev, bool use_zmp, bool may_coast,
             const Probe& probe) {
    if (use_zmp && probe.ok) {
      double actual, slide;
      margins(probe.wrench, actual, slide);
      if (actual >= p_.zmp_margin - 1e-3 && slide <= 1e-3) {
        warm_ = probe.v;
        has_warm_ = true;
        return {0.0, 0.0, probe.q, {probe.v, false}, actual};
      }
    }
    Step best = sequential_qp(a, b, v_sec, lower, upper, q_now, v_prev, use_zmp);
    if (may_coast && use_zmp && (best.result.relaxed || best.short_by > 1e-3)) {
      VectorXd coast = v_sec;
      for (int j = 0; j < p_.idx_v.size(); ++j) coast(p_.idx_v(j)) = v_prev(p_.idx_v(j));
      Step alt = sequential_qp(a, b, coast, lower, upper, q_now, v_prev, use_zmp);
      if (alt.better_than(best)) best = alt;
    }
    return best;
  }

  // the best iterate of the sequential QP (BalanceTracker._sequential_qp)
  Step sequential_qp(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const VectorXd& lower,
                     const VectorXd& upper, const VectorXd& q_now, const VectorXd& v_prev, bool use_zmp) {
    const int nv = model_.nv;
    const double fps = p_.fps, dt = dt_;
    std::optional<VectorXd> guess;
    VectorXd offset = VectorXd::Zero(nv);
    double margin = p_.zmp_margin;
    const MatrixXd& fr = *active_rows_;
    const bool has_friction = fr.rows() > 0;
    const double max_offset = p_.offsets.maxCoeff();
    bool have_best = false;
    Step best;
    Solution result;
    const int iterations = use_zmp ? std::max(p_.zmp_iterations, 1) : 1;
    for (int it = 0; it < iterations; ++it) {
      if (use_zmp) {
        MatrixXd w_lin;
        VectorXd w0;
        linearised_wrench(q_now, v_prev, guess ? *guess : v_prev, w_lin, w0);
        MatrixXd rows = wrench_rows(margin);
        MatrixXd g = rows * w_lin;
        VectorXd h = -rows * w0 - g * offset;
        MatrixXd g_all = g;
        VectorXd h_all = h;
        const int n_zmp = static_cast<int>(g.rows());
        if (has_friction) {
          MatrixXd g2 = fr * w_lin;
          VectorXd h2 = -fr * w0 - g2 * offset;
          g_all.conservativeResize(g.rows() + g2.rows(), nv);
          g_all.bottomRows(g2.rows()) = g2;
          h_all.conservativeResize(h.size() + h2.size());
          h_all.tail(h2.size()) = h2;
        }
        result = qp_solve(a, b, v_sec, lower, upper, 3, &g_all, &h_all, n_zmp, has_friction);
      } else if (p_.use_qp) {
        result = qp_solve(a, b, v_sec, lower, upper, 3, nullptr, nullptr, 0, false);
      } else {
        result.v = v_sec + damped_solve(a, b - a * v_sec, p_.pinv_damping);
        result.relaxed = false;
      }
      VectorXd q = pinocchio::integrate(model_, q_now, VectorXd(result.v * dt));
      if (p_.sole_projection) {
        update(q);
        q = project_soles();
      }
      if (!use_zmp) return {0.0, 0.0, q, result, std::numeric_limits<double>::infinity()};
      const VectorXd v_eff = pinocchio::difference(model_, q_now, q) * fps;
      double actual, slide;
      realised(q_now, q, v_prev, actual, slide);
      const double short_by = std::max(p_.zmp_margin - actual, 0.0), slide_by = std::max(slide, 0.0);
      if (!have_best || short_by < best.short_by || (short_by == best.short_by && slide_by < best.slide_by)) {
        have_best = true;
        best = {short_by, slide_by, q, result, actual};
      }
      if (result.relaxed || (actual >= p_.zmp_margin - 1e-3 && slide <= 1e-3)) break;
      // sequential QP: re-linearise about what was realised; tighten the margin by what was missed
      offset = v_eff - result.v;
      guess = VectorXd(0.5 * (v_eff + (guess ? *guess : v_prev)));
      if (actual < p_.zmp_margin) margin = std::min(margin + (p_.zmp_margin - actual), 0.5 * max_offset);
    }
    return best;
  }

  // ZMP margin (m) and friction excess per newton of the step q_now -> q as realised (BalanceTracker._realised)
  void realised(const VectorXd& q_now, const VectorXd& q, const VectorXd& v_prev, double& actual, double& slide) {
    margins(realised_wrench(q_now, q, v_prev), actual, slide);
  }

  // the ground wrench of this frame for the step q_now -> q (BalanceTracker._realised_wrench)
  Eigen::Matrix<double, 6, 1> realised_wrench(const VectorXd& q_now, const VectorXd& q, const VectorXd& v_prev) {
    const double fps = p_.fps;
    const VectorXd v_eff = pinocchio::difference(model_, q_now, q) * fps;
    return contact_wrench(q_now, 0.5 * (v_prev + v_eff), (v_eff - v_prev) * fps);
  }

  // ZMP margin and friction excess of a wrench against the active rows (BalanceTracker._margins)
  void margins(const Eigen::Matrix<double, 6, 1>& wrench, double& actual, double& slide) const {
    const Eigen::Vector2d zmp_k = zmp_of(wrench);
    actual = (p_.offsets - p_.normals * zmp_k).minCoeff();
    if (p_.share_offsets.size() > 0)
      actual = std::min(actual, p_.zmp_margin + (p_.share_offsets - p_.share_normals * zmp_k).minCoeff());
    const MatrixXd& fr = *active_rows_;
    slide = fr.rows() > 0 ? (fr * wrench).maxCoeff() / std::max(wrench(2), 1e-6) : 0.0;
  }

  // the equality-constrained optimum if it lies inside the bounds (QPSolver.equality_step)
  bool equality_step(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const VectorXd& lower,
                     const VectorXd& upper, VectorXd& v) const {
    const int n = static_cast<int>(a.cols());
    const VectorXd& w = p_.weights;
    const VectorXd diag = w.array() + p_.regularisation;
    const VectorXd target = (v_sec.array() * w.array() / diag.array()).matrix();
    const VectorXd inv = diag.cwiseInverse();
    MatrixXd gram = (a * inv.asDiagonal()) * a.transpose();
    Eigen::LLT<MatrixXd> llt(gram);
    if (llt.info() != Eigen::Success) return false;
    v = target + inv.cwiseProduct(a.transpose() * llt.solve(b - a * target));
    for (int i = 0; i < n; ++i) {
      const double lo = std::isfinite(lower(i)) ? lower(i) : -kBig, hi = std::isfinite(upper(i)) ? upper(i) : kBig;
      if (v(i) < lo || v(i) > hi) return false;
    }
    return true;
  }

  // rows R with R w <= 0: the ZMP `margin` inside the polygon, then the load-sharing half-planes
  MatrixXd wrench_rows(double margin) const {
    const int k = static_cast<int>(p_.normals.rows()), l = static_cast<int>(p_.share_normals.rows());
    MatrixXd rows = MatrixXd::Zero(k + l, 6);
    for (int i = 0; i < k; ++i) {
      rows(i, 2) = -(p_.offsets(i) - margin);
      rows(i, 3) = p_.normals(i, 1);
      rows(i, 4) = -p_.normals(i, 0);
    }
    for (int i = 0; i < l; ++i) {
      rows(k + i, 2) = -p_.share_offsets(i);
      rows(k + i, 3) = p_.share_normals(i, 1);
      rows(k + i, 4) = -p_.share_normals(i, 0);
    }
    return rows;
  }

  // ik.solvers.QPSolver.solve: fast equality-constrained path, then proxsuite with the fallback chain
  Solution qp_solve(const MatrixXd& a, const VectorXd& b, const VectorXd& v_sec, const VectorXd& lower,
                    const VectorXd& upper, int com_rows, const MatrixXd* g_all, const VectorXd* h_all, int n_zmp,
                    bool has_friction) {
    const int n = static_cast<int>(a.cols()), m = static_cast<int>(a.rows());
    const VectorXd& w = p_.weights;
    const VectorXd diag = w.array() + p_.regularisation;
    VectorXd lo(n), hi(n);
    for (int i = 0; i < n; ++i) {
      lo(i) = std::isfinite(lower(i)) ? lower(i) : -kBig;
      hi(i) = std::isfinite(upper(i)) ? upper(i) : kBig;
    }
    // fast path
    {
      const VectorXd target = (v_sec.array() * w.array() / diag.array()).matrix();
      const VectorXd inv = diag.cwiseInverse();
      const MatrixXd ainv = a * inv.asDiagonal();
      MatrixXd gram = ainv * a.transpose();
      Eigen::LLT<MatrixXd> llt(gram);
      if (llt.info() == Eigen::Success) {
        const VectorXd lam = llt.solve(b - a * target);
        const VectorXd v = target + inv.cwiseProduct(a.transpose() * lam);
        bool ok = (v.array() >= lo.array()).all() && (v.array() <= hi.array()).all();
        if (ok && g_all != nullptr) ok = (((*g_all) * v - *h_all).array() <= 0.0).all();
        if (ok) {
          warm_ = v;
          has_warm_ = true;
          return {v, false};
        }
      }
    }
    const MatrixXd hess = diag.asDiagonal();
    const VectorXd grad = -(w.array() * v_sec.array()).matrix();
    struct Attempt {
      int soft;
      int rows;  // inequality rows kept (a prefix of g_all)
    };
    std::vector<Attempt> attempts;
    const int n_all = g_all != nullptr ? static_cast<int>(g_all->rows()) : 0;
    attempts.push_back({0, n_all});
    attempts.push_back({com_rows, n_all});
    if (has_friction && n_zmp > 0) attempts.push_back({com_rows, n_zmp});
    if (g_all != nullptr) attempts.push_back({com_rows, 0});
    attempts.push_back({m, 0});
    for (const Attempt& at : attempts) {
      VectorXd v;
      if (!proxqp_solve(hess, grad, a, b, lo, hi, g_all, h_all, at.rows, at.soft, v)) continue;
      if (at.soft < m && (a.bottomRows(m - at.soft) * v - b.tail(m - at.soft)).norm() > 1e-6) continue;
      warm_ = v;
      has_warm_ = true;
      const bool dropped = g_all != nullptr && at.rows < n_all;
      return {v.cwiseMax(lo).cwiseMin(hi), at.soft > 0 || dropped};
    }
    has_warm_ = false;
    return {v_sec.cwiseMax(lo).cwiseMin(hi), true};
  }

  bool proxqp_solve(MatrixXd hess, VectorXd grad, const MatrixXd& a_full, const VectorXd& b_full, const VectorXd& lo,
                    const VectorXd& hi, const MatrixXd* g_all, const VectorXd* h_all, int n_rows, int soft,
                    VectorXd& v) {
    namespace pq = proxsuite::proxqp;
    const int m = static_cast<int>(a_full.rows());
    if (soft > 0) {
      const MatrixXd as = a_full.topRows(soft);
      hess += p_.relax_weight * as.transpose() * as;
      grad -= p_.relax_weight * as.transpose() * b_full.head(soft);
    }
    const int n_eq = m - soft;
    MatrixXd a = a_full.bottomRows(n_eq);
    VectorXd b = b_full.tail(n_eq);
    // joint bounds as proxsuite's box constraints, the ZMP/friction rows as general inequalities
    std::optional<MatrixXd> c;
    std::optional<VectorXd> c_lo, c_hi;
    if (n_rows > 0) {
      c = g_all->topRows(n_rows);
      c_lo = VectorXd::Constant(n_rows, -1e12);
      c_hi = h_all->head(n_rows);
    }
    std::optional<MatrixXd> a_eq;
    std::optional<VectorXd> b_eq;
    if (n_eq > 0) {
      a_eq = a;
      b_eq = b;
    }
    std::optional<VectorXd> x0;
    if (has_warm_) x0 = warm_;
    const auto guess = has_warm_ ? pq::InitialGuessStatus::WARM_START
                                 : pq::InitialGuessStatus::EQUALITY_CONSTRAINED_INITIAL_GUESS;
    pq::Results<double> res = pq::dense::solve<double>(
        hess, grad, ref_of(a_eq), ref_of(b_eq), ref_of(c), ref_of(c_lo), ref_of(c_hi), VecRef(lo), VecRef(hi),
        ref_of(x0), std::nullopt, std::nullopt, 1e-9, std::nullopt, std::nullopt, std::nullopt, std::nullopt,
        std::nullopt, p_.qp_preconditioner, false, 4000, guess);
    if (res.info.status != pq::QPSolverOutput::PROXQP_SOLVED) return false;
    v = res.x;
    const double tol = 1e-6;
    if ((v.array() < lo.array() - tol).any() || (v.array() > hi.array() + tol).any()) return false;
    if (n_rows > 0) {
      const VectorXd h = h_all->head(n_rows);
      const VectorXd lhs = g_all->topRows(n_rows) * v;
      if ((lhs.array() > h.array() + 1e-6 * (1.0 + h.array().abs())).any()) return false;
    }
    return true;
  }

  pinocchio::Model model_;
  BalanceParams p_;
  pinocchio::Data kin_, dyn_;
  double dt_ = 0.01;
  pinocchio::SE3 sole_targets_[2];
  Eigen::Matrix3d base_target_;
  VectorXd q_;
  Eigen::Vector3d com_;
  MatrixXd jcom_;
  std::vector<MatrixXd> jac_sole_;
  std::deque<VectorXd> history_;
  std::deque<Eigen::Vector3d> com_history_;
  Eigen::Vector2d zmp_ref_, integral_;
  VectorXd warm_;
  bool has_warm_ = false;
  const MatrixXd* active_rows_ = nullptr;
  int relaxed_frames_ = 0;
  int margin_shortfalls_ = 0;
};

VectorXd step_with_base(BalanceCore& core, const VectorXd& target, const VectorXd& velocity,
                        const Eigen::Matrix3d& base) {
  return core.step(target, velocity, &base);
}

VectorXd step_without_base(BalanceCore& core, const VectorXd& target, const VectorXd& velocity) {
  return core.step(target, velocity, nullptr);
}

// Velocities and accelerations (N, nv) of configurations (N, nq) (stabiliser.zmp.finite_difference_motion).
void finite_differences(const pinocchio::Model& model, const MatrixXd& configurations, double fps, MatrixXd& v,
                        MatrixXd& acc) {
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

bp::tuple finite_difference_motion(const pinocchio::Model& model, const MatrixXd& configurations, double fps) {
  if (configurations.cols() != model.nq) throw std::invalid_argument("configurations must have nq columns");
  MatrixXd v, acc;
  finite_differences(model, configurations, fps, v, acc);
  return bp::make_tuple(v, acc);
}

// Velocities, accelerations (stabiliser.zmp.finite_difference_motion), multibody ZMP and CoM of a whole
// trajectory: configurations (N, nq) at fps -> (v (N, nv), a (N, nv), zmp (N, 2), com (N, 3)).
bp::tuple trajectory_dynamics(const pinocchio::Model& model, const MatrixXd& configurations, double fps,
                              double z_ground) {
  const int n = static_cast<int>(configurations.rows());
  if (configurations.cols() != model.nq) throw std::invalid_argument("configurations must have nq columns");
  if (n < 1) throw std::invalid_argument("an empty trajectory");
  pinocchio::Data data(model);
  MatrixXd v, acc, zmp(n, 2), com(n, 3);
  finite_differences(model, configurations, fps, v, acc);
  for (int k = 0; k < n; ++k) {
    const VectorXd q = configurations.row(k).transpose();
    const VectorXd& tau = pinocchio::rnea(model, data, q, VectorXd(v.row(k).transpose()), VectorXd(acc.row(k).transpose()));
    pinocchio::Force world = data.liMi[1].act(pinocchio::Force(Eigen::Matrix<double, 6, 1>(tau.head<6>())));
    const Eigen::Vector3d f = world.linear(), m = world.angular();
    zmp(k, 0) = (z_ground * f(0) - m(1)) / f(2);
    zmp(k, 1) = (m(0) + z_ground * f(1)) / f(2);
    com.row(k) = pinocchio::centerOfMass(model, data, q, false).transpose();
  }
  return bp::make_tuple(v, acc, zmp, com);
}

// The kinematic floor of the benchmark, without Python in the loop: per configuration (N, nq), forward
// kinematics with all joint Jacobians, frame placements, the CoM Jacobian and the given frames'
// Jacobians (LOCAL). Returns the seconds spent.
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

}  // namespace

BOOST_PYTHON_MODULE(_balance_native) {
  eigenpy::enableEigenPy();
  eigenpy::enableEigenPySpecific<Eigen::Vector2i>();
  eigenpy::enableEigenPySpecific<Eigen::Matrix4d>();
  bp::class_<BalanceParams>("BalanceParams", "Every number the native balance step needs (see ik.balance).")
      .def_readwrite("fps", &BalanceParams::fps)
      .def_readwrite("sole_frames", &BalanceParams::sole_frames)
      .def_readwrite("sole_target_0", &BalanceParams::sole_target_0)
      .def_readwrite("sole_target_1", &BalanceParams::sole_target_1)
      .def_readwrite("sole_gain", &BalanceParams::sole_gain)
      .def_readwrite("com_height_gain", &BalanceParams::com_height_gain)
      .def_readwrite("com_height", &BalanceParams::com_height)
      .def_readwrite("posture_gain", &BalanceParams::posture_gain)
      .def_readwrite("base_gain", &BalanceParams::base_gain)
      .def_readwrite("idx_q", &BalanceParams::idx_q)
      .def_readwrite("idx_v", &BalanceParams::idx_v)
      .def_readwrite("lower", &BalanceParams::lower)
      .def_readwrite("upper", &BalanceParams::upper)
      .def_readwrite("vmax", &BalanceParams::vmax)
      .def_readwrite("weights", &BalanceParams::weights)
      .def_readwrite("normals", &BalanceParams::normals)
      .def_readwrite("offsets", &BalanceParams::offsets)
      .def_readwrite("share_normals", &BalanceParams::share_normals)
      .def_readwrite("share_offsets", &BalanceParams::share_offsets)
      .def_readwrite("friction_rows", &BalanceParams::friction_rows)
      .def_readwrite("twist_rows", &BalanceParams::twist_rows)
      .def_readwrite("zmp_margin", &BalanceParams::zmp_margin)
      .def_readwrite("zmp_iterations", &BalanceParams::zmp_iterations)
      .def_readwrite("use_qp", &BalanceParams::use_qp)
      .def_readwrite("sole_projection", &BalanceParams::sole_projection)
      .def_readwrite("centre", &BalanceParams::centre)
      .def_readwrite("gamma", &BalanceParams::gamma)
      .def_readwrite("k_xi", &BalanceParams::k_xi)
      .def_readwrite("integral_limit", &BalanceParams::integral_limit)
      .def_readwrite("variable_height", &BalanceParams::variable_height)
      .def_readwrite("z_ground", &BalanceParams::z_ground)
      .def_readwrite("regularisation", &BalanceParams::regularisation)
      .def_readwrite("relax_weight", &BalanceParams::relax_weight)
      .def_readwrite("pinv_damping", &BalanceParams::pinv_damping)
      .def_readwrite("qp_preconditioner", &BalanceParams::qp_preconditioner);
  bp::class_<BalanceCore, boost::noncopyable>(
      "BalanceCore", "The balanced two-task IK step (ik.balance.BalanceTracker.step) in C++.",
      bp::init<const pinocchio::Model&, const BalanceParams&, const VectorXd&, const Eigen::Matrix3d&>(
          bp::args("self", "model", "params", "q_start", "base_orientation")))
      .def("step", &step_with_base, bp::args("self", "joint_target", "joint_velocity", "base_orientation"))
      .def("step", &step_without_base, bp::args("self", "joint_target", "joint_velocity"))
      .def("run", &BalanceCore::run, bp::args("self", "targets", "velocities", "orientations"),
           "Frames 1..N-1 from targets (N, J), velocities (N, J), orientations (3N, 3) or (0, 3); "
           "returns (configurations (N, nq), com (N, 3), zmp_reference (N, 2)).")
      .add_property("q", &BalanceCore::q)
      .add_property("com", &BalanceCore::com)
      .add_property("zmp_ref", &BalanceCore::zmp_ref)
      .add_property("integral", &BalanceCore::integral)
      .add_property("relaxed_frames", &BalanceCore::relaxed_frames)
      .add_property("margin_shortfalls", &BalanceCore::margin_shortfalls)
      .add_property("history", &BalanceCore::history);
  bp::scope().attr("pinocchio_version") = PINOCCHIO_VERSION;
  bp::scope().attr("eigenpy_version") = EIGENPY_VERSION;
  bp::scope().attr("proxsuite_version") = PROXSUITE_VERSION;
  bp::def("kinematic_floor", &kinematic_floor, bp::args("model", "configurations", "frames"),
          "Seconds for FK + joint Jacobians + CoM Jacobian + the frames' Jacobians over the configurations.");
  bp::def("finite_difference_motion", &finite_difference_motion, bp::args("model", "configurations", "fps"),
          "(v (N, nv), a (N, nv)) of configurations (N, nq) sampled at fps.");
  bp::def("trajectory_dynamics", &trajectory_dynamics, bp::args("model", "configurations", "fps", "z_ground"),
          "(v (N, nv), a (N, nv), zmp (N, 2), com (N, 3)) of configurations (N, nq) sampled at fps.");
}
