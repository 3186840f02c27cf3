// Joint-space inertia and effective mass. See dynamics.hpp.
#include "proxguard/model/dynamics.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

namespace proxguard {

void joint_space_inertia(const RobotModel& model, const LinkFrames& frames, JointMatrix& out) {
  const int n = model.num_joints;
  out.setZero(n, n);
  if (!model.has_inertia) return;
  Jacobian6 j;
  for (int i = 0; i < n; ++i) {
    const LinkInertia& in = model.inertias[static_cast<std::size_t>(i)];
    const Iso3& f = frames.frames[static_cast<std::size_t>(i + 1)];
    point_jacobian(model, frames, i + 1, f * in.com_m, j);
    const Mat3 inertia_base = f.linear() * in.inertia_kg_m2 * f.linear().transpose();
    const auto jv = j.topRows<3>();
    const auto jw = j.bottomRows<3>();
    out.noalias() += in.mass_kg * jv.transpose() * jv;
    out.noalias() += jw.transpose() * inertia_base * jw;
  }
  out = 0.5 * (out + out.transpose()).eval();
}

double effective_mass(const RobotModel& model, const LinkFrames& frames, int link, const Vec3& point_base,
                      const Vec3& direction) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!model.has_inertia) return kNaN;
  JointMatrix m;
  joint_space_inertia(model, frames, m);
  const int n = model.num_joints;
  // Fixed 8 x 8 storage (the unused block the identity, the unused entries 0), so that the
  // factorisation works on whole, initialised vectors.
  using Mat8 = Eigen::Matrix<double, kMaxJoints, kMaxJoints>;
  using Vec8 = Eigen::Matrix<double, kMaxJoints, 1>;
  Mat8 m8 = Mat8::Identity();
  m8.topLeftCorner(n, n) = m;
  const Eigen::LLT<Mat8> llt(m8);
  if (llt.info() != Eigen::Success) return kNaN;
  Jacobian3 jv;
  point_jacobian_translational(model, frames, link, point_base, jv);
  Vec8 g = Vec8::Zero();  // the generalised force of a unit force along u
  for (int j = 0; j < n; ++j) g(j) = jv.col(j).dot(direction);
  if (g.squaredNorm() == 0.0) return std::numeric_limits<double>::infinity();
  const double inverse_mass = g.dot(llt.solve(g));  // u^T Jv M^-1 Jv^T u
  if (!(inverse_mass > 0.0)) return std::numeric_limits<double>::infinity();
  return 1.0 / inverse_mass;
}

}  // namespace proxguard
