// Contact hardness at a simulated contact. See contact.hpp.
#include "proxguard/sim/contact.hpp"

#include <cmath>
#include <limits>

#include "proxguard/model/dynamics.hpp"
#include "proxguard/sim/render.hpp"

namespace proxguard {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Outward unit normal of the obstacle's distance field at x (central differences); the
/// direction from the obstacle's reference point when x sits on a ridge of the field.
Vec3 outward_normal(const ObstacleSpec& o, double t, const Vec3& x) {
  constexpr double h = 1e-6;
  Vec3 g;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = h;
    g[a] = (obstacle_point_distance(o, t, x + e) - obstacle_point_distance(o, t, x - e)) / (2.0 * h);
  }
  if (g.norm() > 1e-6) return g.normalized();
  const Vec3 d = x - obstacle_position(o, t);
  return d.norm() > 1e-12 ? Vec3(d.normalized()) : Vec3::UnitZ();
}

}  // namespace

ContactMetrics measure_contact(const Scenario& scenario, double t_s, const RobotModel& robot,
                               const LinkFrames& frames, const JointVec& qdot) noexcept {
  ContactMetrics c;
  double best = std::numeric_limits<double>::infinity();
  double best_s = 0.0;
  for (std::size_t k = 0; k < scenario.obstacles.size(); ++k) {
    const ObstacleSpec& o = scenario.obstacles[k];
    for (int i = 0; i < robot.num_capsules; ++i) {
      const Capsule cap = capsule_in_base(robot, frames, i);
      const auto along = [&](double s) {
        return obstacle_point_distance(o, t_s, cap.a + s * (cap.b - cap.a));
      };
      const double s = argmin_convex_01(along);
      const double d = along(s) - cap.radius_m;
      if (d < best) {
        best = d;
        best_s = s;
        c.obstacle = static_cast<int>(k);
        c.capsule = i;
      }
    }
  }
  if (c.capsule < 0) return c;
  c.valid = true;
  c.t_s = t_s;
  const ObstacleSpec& o = scenario.obstacles[static_cast<std::size_t>(c.obstacle)];
  const Capsule cap = capsule_in_base(robot, frames, c.capsule);
  c.link = robot.capsules[static_cast<std::size_t>(c.capsule)].link;
  const Vec3 axis_point = cap.a + best_s * (cap.b - cap.a);
  c.normal = -outward_normal(o, t_s, axis_point);
  c.point_m = axis_point + cap.radius_m * c.normal;

  Jacobian3 jv;
  point_jacobian_translational(robot, frames, c.link, c.point_m, jv);
  const Vec3 v_arm = jv * qdot;
  c.arm_speed_m_s = v_arm.dot(c.normal);
  c.normal_speed_m_s = (v_arm - obstacle_velocity(o, t_s)).dot(c.normal);

  const BodyRegionLimits& body = body_region_limits(o.body_region);
  c.region = o.body_region;
  c.body_mass_kg = body.effective_mass_kg;
  c.energy_limit_j = body.energy_limit_j;
  c.robot_mass_kg = effective_mass(robot, frames, c.link, c.point_m, c.normal);
  c.reduced_mass_kg = std::isnan(c.robot_mass_kg) ? kNaN
                      : std::isinf(c.robot_mass_kg)
                          ? body.effective_mass_kg
                          : 1.0 / (1.0 / body.effective_mass_kg + 1.0 / c.robot_mass_kg);
  const double v = std::max(c.normal_speed_m_s, 0.0);
  c.energy_j = 0.5 * c.reduced_mass_kg * v * v;
  c.energy_known = std::isfinite(c.energy_j);
  c.within_limit = c.energy_known && c.energy_j <= c.energy_limit_j;

  c.vsj_alignment = kNaN;
  c.vsj_compliance_m_per_n = kNaN;
  if (robot.vsj_joint >= 0) {
    const Vec3 col = jv.col(robot.vsj_joint);  // dp/dq_vsj (zero when the VSJ does not move p)
    if (col.norm() > 1e-9) {
      const double along_n = col.dot(c.normal);
      c.vsj_alignment = std::abs(along_n) / col.norm();
      if (robot.vsj_stiffness_nm_per_rad > 0.0)
        c.vsj_compliance_m_per_n = along_n * along_n / robot.vsj_stiffness_nm_per_rad;
    }
  }
  return c;
}

}  // namespace proxguard
