// Lagrangian (exact) path: full M(q) from link Jacobians (seed eq. 16), G from the potential
// (eq. 17), and the Coriolis matrix from the Christoffel symbols of M (eq. 15 and 18 give
// M q_ddot + C q_dot + G = tau). dM/dq is exact: M is evaluated on forward-mode dual numbers
// (Eigen's AutoDiffScalar with fixed-capacity derivative vectors) carrying one derivative per
// configuration coordinate that M depends on (phi and the arm joints; M does not depend on
// x, y or the wheel angles).
#include <Eigen/Core>
// clang-format off
#include <unsupported/Eigen/AutoDiff>
// clang-format on

#include "kinematics_impl.hpp"
#include "plant/dynamics.hpp"
#include "plant/kinematics.hpp"

namespace plant {
namespace {

template <typename S>
using MatQS = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxQ, kMaxQ>;
template <typename S>
using VecQS = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, kMaxQ, 1>;
template <typename S>
using JacS = Eigen::Matrix<S, 3, Eigen::Dynamic, 0, 3, kMaxQ>;

using Deriv = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxArmLinks + 1, 1>;
using AD = Eigen::AutoDiffScalar<Deriv>;

template <typename S>
void add_body(MatQS<S>& M, VecQS<S>& G, double mass, double g, const JacS<S>& Jv, const JacS<S>& Jw,
              const detail::Mat3<S>& I_world) {
  M += S(mass) * (Jv.transpose() * Jv);
  M += Jw.transpose() * (I_world * Jw);
  G += S(mass * g) * Jv.row(2).transpose();
}

// M(q) and G(q) in world coordinates, generic in the scalar. q has nq entries.
template <typename S>
void full_mass_matrix(const Model& model, const VecQS<S>& q, MatQS<S>& M, VecQS<S>& G) {
  using detail::Mat3;
  using detail::Vec3;
  using std::cos;
  using std::sin;
  const int nq = model.nq(), n = model.num_links(), qa = model.arm_q_offset();
  const bool mobile = !model.fixed_base();
  const double g = model.gravity();
  M.setZero(nq, nq);
  G.setZero(nq);

  Mat3<S> Rz = Mat3<S>::Identity();
  if (mobile) {
    const S c = cos(q(2)), s = sin(q(2));
    Rz << c, -s, S(0), s, c, S(0), S(0), S(0), S(1);
  }
  const Vec3<S> ez(S(0), S(0), S(1));

  // Jacobian columns of a point fixed in B (given in B) for x, y, phi.
  auto base_columns = [&](const Vec3<S>& p_B, JacS<S>& Jv, JacS<S>& Jw) {
    Jv.setZero(3, nq);
    Jw.setZero(3, nq);
    if (!mobile) return;
    Jv(0, 0) = S(1);
    Jv(1, 1) = S(1);
    Jv.col(2) = ez.cross(Vec3<S>(Rz * p_B));
    Jw.col(2) = ez;
  };

  JacS<S> Jv(3, nq), Jw(3, nq);
  if (mobile) {
    const BaseParams& b = model.base();
    Mat3<S> Ic = Mat3<S>::Zero();
    Ic(2, 2) = S(b.chassis_yaw_inertia);
    base_columns(Vec3<S>(S(b.com_offset), S(0), S(0)), Jv, Jw);
    add_body(M, G, b.chassis_mass, g, Jv, Jw, Mat3<S>(Rz * Ic * Rz.transpose()));
    Mat3<S> Iw = Mat3<S>::Zero();
    Iw(0, 0) = S(b.motor_inertia);
    Iw(1, 1) = S(b.wheel_spin_inertia);
    Iw(2, 2) = S(b.motor_inertia);
    const Mat3<S> Iw_world = Rz * Iw * Rz.transpose();
    for (int k = 0; k < 2; ++k) {
      base_columns(Vec3<S>(S(0), S(k == 0 ? -b.half_track : b.half_track), S(0)), Jv, Jw);
      Jw.col(3 + k) = Rz.col(1);  // spin about y_B
      add_body(M, G, b.wheel_mass, g, Jv, Jw, Iw_world);
    }
  }
  if (n > 0) {
    std::array<Mat3<S>, kMaxArmLinks + 1> R;
    std::array<Vec3<S>, kMaxArmLinks + 1> o;
    VecQS<S> qarm = q.segment(qa, n);
    std::array<Vec3<S>, kMaxArmLinks> z, p;
    detail::arm_frames<S>(model, qarm.data(), R.data(), o.data(), z.data(), p.data());
    for (int i = 0; i < n; ++i) {
      const Link& l = model.link(i);
      const Vec3<S> c = o[i + 1] + R[i + 1] * l.com.cast<S>();
      base_columns(c, Jv, Jw);
      for (int j = 0; j <= i; ++j) {
        if (model.link(j).type == JointType::prismatic) {
          Jv.col(qa + j) = Rz * z[j];
          Jw.col(qa + j).setZero();
        } else {
          Jv.col(qa + j) = Rz * z[j].cross(Vec3<S>(c - p[j]));
          Jw.col(qa + j) = Rz * z[j];
        }
      }
      const Mat3<S> Rw = Rz * R[i + 1];
      add_body(M, G, l.mass, g, Jv, Jw, Mat3<S>(Rw * l.inertia.cast<S>() * Rw.transpose()));
      M(qa + i, qa + i) += S(l.armature);  // reflected rotor inertia, on the joint's coordinate
    }
  }
}

// Indices (in q) of the coordinates M depends on: phi (mobile) and the arm joints.
int config_coordinates(const Model& model, std::array<int, kMaxArmLinks + 1>& idx) {
  int nd = 0;
  if (!model.fixed_base()) idx[nd++] = 2;
  for (int i = 0; i < model.num_links(); ++i) idx[nd++] = model.arm_q_offset() + i;
  return nd;
}

// dM/dq_k for every coordinate k (zero matrices for coordinates M does not depend on).
void mass_matrix_partials(const Model& model, const VecQ& q, std::array<MatQ, kMaxQ>& dM) {
  const int nq = model.nq();
  std::array<int, kMaxArmLinks + 1> idx{};
  const int nd = config_coordinates(model, idx);
  VecQS<AD> qa(nq);
  for (int i = 0; i < nq; ++i) qa(i) = AD(q(i), Deriv::Zero(nd));
  for (int k = 0; k < nd; ++k) qa(idx[k]).derivatives()(k) = 1.0;
  MatQS<AD> M;
  VecQS<AD> G;
  full_mass_matrix<AD>(model, qa, M, G);
  for (int k = 0; k < nq; ++k) dM[k].setZero(nq, nq);
  for (int r = 0; r < nq; ++r) {
    for (int c = 0; c < nq; ++c) {
      const Deriv& d = M(r, c).derivatives();
      for (int k = 0; k < d.size(); ++k) dM[idx[k]](r, c) = d(k);
    }
  }
}

}  // namespace

MatQ mass_matrix(const Model& model, const VecQ& q) {
  check_size("mass_matrix: q", q.size(), model.nq());
  MatQ M;
  VecQ G;
  full_mass_matrix<double>(model, q, M, G);
  return M;
}

VecQ gravity_vector(const Model& model, const VecQ& q) {
  check_size("gravity_vector: q", q.size(), model.nq());
  MatQ M;
  VecQ G;
  full_mass_matrix<double>(model, q, M, G);
  return G;
}

MatQ mass_matrix_dot(const Model& model, const VecQ& q, const VecQ& q_dot) {
  check_size("mass_matrix_dot: q", q.size(), model.nq());
  check_size("mass_matrix_dot: q_dot", q_dot.size(), model.nq());
  std::array<MatQ, kMaxQ> dM;
  mass_matrix_partials(model, q, dM);
  MatQ Md = MatQ::Zero(model.nq(), model.nq());
  for (int k = 0; k < model.nq(); ++k) Md += dM[k] * q_dot(k);
  return Md;
}

MatQ coriolis_matrix(const Model& model, const VecQ& q, const VecQ& q_dot) {
  check_size("coriolis_matrix: q", q.size(), model.nq());
  check_size("coriolis_matrix: q_dot", q_dot.size(), model.nq());
  const int nq = model.nq();
  std::array<MatQ, kMaxQ> dM;
  mass_matrix_partials(model, q, dM);
  // C_ij = 1/2 sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) q_dot_k = 1/2 (M_dot + A - A')
  // with column j of A equal to (dM/dq_j) q_dot.
  MatQ Md = MatQ::Zero(nq, nq), A(nq, nq);
  for (int k = 0; k < nq; ++k) {
    Md += dM[k] * q_dot(k);
    A.col(k) = dM[k] * q_dot;
  }
  return 0.5 * (Md + A - A.transpose());
}

ReducedTerms reduced_terms_lagrangian(const Model& model, const VecQ& q, const VecV& eta) {
  check_size("reduced_terms_lagrangian: q", q.size(), model.nq());
  check_size("reduced_terms_lagrangian: eta", eta.size(), model.nv());
  MatQV S, Sd;
  nullspace_matrix(model, q, S);
  nullspace_matrix_dot(model, q, eta, Sd);
  const VecQ q_dot = S * eta;
  MatQ M;
  VecQ G;
  full_mass_matrix<double>(model, q, M, G);
  const MatQ C = coriolis_matrix(model, q, q_dot);
  const MatQ Md = mass_matrix_dot(model, q, q_dot);
  ReducedTerms t;
  t.Mbar = S.transpose() * M * S;
  t.Cbar = S.transpose() * (M * Sd + C * S);
  t.Gbar = S.transpose() * G;
  t.Mbar_dot = Sd.transpose() * M * S + S.transpose() * Md * S + S.transpose() * M * Sd;
  return t;
}

}  // namespace plant
