// Repulsive term (eqs. 2-3): displacement clamp and damped least-squares pseudo-inverse.
#include "proxguard/control/repulsive.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

namespace proxguard {

namespace {
using SubJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints>;
using SubVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
}  // namespace

Vec3 repulsive_displacement(const Vec3& force, double gain_m_per_n, double max_displacement_m) noexcept {
  if (!force.allFinite() || !std::isfinite(gain_m_per_n) || !std::isfinite(max_displacement_m)) {
    return Vec3::Zero();
  }
  Vec3 dx = gain_m_per_n * force;  // eq. 3: dx_i from the force sum f_i of eq. 1
  const double n = dx.norm();
  const double cap = std::max(0.0, max_displacement_m);
  if (n > cap) dx *= cap / n;
  return dx;
}

double dls_gain_bound(const DlsParams& params) noexcept {
  const double lm = params.damping_max;
  const double eps = params.sigma_threshold;
  if (!(eps > 0.0)) return std::numeric_limits<double>::infinity();
  if (lm < eps / std::sqrt(2.0)) {
    if (!(lm > 0.0)) return std::numeric_limits<double>::infinity();
    // sigma / (c sigma^2 + lm^2), c = 1 - lm^2 / eps^2, peaks at sigma = lm / sqrt(c) < eps.
    const double c = 1.0 - lm * lm / (eps * eps);
    return 1.0 / (2.0 * lm * std::sqrt(c));
  }
  return 1.0 / eps;  // increasing on [0, eps], then 1 / sigma
}

bool damped_least_squares(const Jacobian3& jacobian, const std::array<bool, kMaxJoints>& mask, const Vec3& dx,
                          const DlsParams& params, JointVec& dq, DlsInfo* info) noexcept {
  const Eigen::Index n = jacobian.cols();
  dq.setZero(n);
  if (info != nullptr) *info = DlsInfo{};
  if (!jacobian.allFinite() || !dx.allFinite()) return false;
  std::array<int, kMaxJoints> index{};
  int k = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    if (mask[static_cast<std::size_t>(j)]) index[static_cast<std::size_t>(k++)] = static_cast<int>(j);
  }
  if (k == 0) return false;
  SubJacobian sub(3, k);
  for (int c = 0; c < k; ++c) sub.col(c) = jacobian.col(index[static_cast<std::size_t>(c)]);

  const Eigen::JacobiSVD<SubJacobian> svd(sub, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& sigma = svd.singularValues();
  const double sigma_min = sigma.size() > 0 ? sigma[sigma.size() - 1] : 0.0;
  const double eps = params.sigma_threshold;
  double lambda2 = 0.0;
  if (eps > 0.0 && sigma_min < eps) {
    const double r = sigma_min / eps;
    lambda2 = (1.0 - r * r) * params.damping_max * params.damping_max;
  }
  // dq_sub = V diag(sigma / (sigma^2 + lambda^2)) U^T dx
  const Eigen::Index r = sigma.size();
  SubVec coeff = svd.matrixU().leftCols(r).transpose() * dx;
  for (Eigen::Index i = 0; i < r; ++i) {
    const double s = sigma[i];
    const double den = s * s + lambda2;
    coeff[i] = den > 0.0 ? coeff[i] * s / den : 0.0;
  }
  const SubVec dq_sub = svd.matrixV().leftCols(r) * coeff;
  for (int c = 0; c < k; ++c) dq[index[static_cast<std::size_t>(c)]] = dq_sub[c];
  if (info != nullptr) {
    info->sigma_min = sigma_min;
    info->lambda = std::sqrt(lambda2);
    info->columns = k;
  }
  return dq.allFinite();
}

}  // namespace proxguard
