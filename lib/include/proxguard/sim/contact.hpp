// How hard a contact is: at the first contact of a simulated run, the relative speed along the
// contact normal, the arm's effective mass along that normal (dynamics.hpp), the energy the
// contact transfers to the body region the obstacle stands for (ISO/TS 15066's two-body model),
// and how much the variable-stiffness joint (VSJ) can yield along the normal, which is what the
// preparatory term (eqs. 4-5) turns the arm for.
//   n        unit normal at the contact, from the arm toward the obstacle
//   v_n      (v_arm(p) - v_obstacle) . n           closing speed, > 0 when approaching
//   m_R      1 / (n^T Jv(p) M(q)^-1 Jv(p)^T n)      arm's effective mass (rigid joints)
//   mu       (1/m_H + 1/m_R)^-1                     reduced mass of the two bodies
//   E        mu max(v_n, 0)^2 / 2                   transferred energy (ISO/TS 15066 A.3, eq. A.4)
//   a_vsj    |n . c| / |c|,  c = dp/dq_vsj          alignment of n with the VSJ's motion, 0..1
//   C_vsj    (n . c)^2 / k_vsj                      compliance along n (m/N) from the VSJ spring
// m_R is the mass of the links the description gives, every joint stiff (the contact moves the
// arm through its joints, no joint spring yields). Motor and gear inertia reflected through the
// joints is not in the descriptions and would add to m_R; the VSJ yielding would lower the mass
// the contact meets at first: a (a_vsj, C_vsj) say how much it can, instead of an assumed impact
// model. ISO/TS 15066's own simplification m_R = M/2 + m_L (A.3.2) is not used: m_R here depends
// on the pose and the contact direction, as the operational-space mass does. Real-time safety: none needed
// (simulator code); measure_contact does not allocate. Derivation and the study's use: docs/evaluation.md,
// "Contact hardness".
#pragma once

#include "proxguard/core/types.hpp"
#include "proxguard/model/robot.hpp"
#include "proxguard/sim/body_region.hpp"
#include "proxguard/sim/scenario.hpp"

namespace proxguard {

struct ContactMetrics {
  bool valid = false;             ///< false: the run had no contact (every other field is then meaningless)
  double t_s = 0.0;               ///< time of the contact sample
  int obstacle = -1;              ///< index in Scenario::obstacles
  int capsule = -1;               ///< robot capsule (RobotModel::capsules) touched
  int link = 0;                   ///< that capsule's link
  Vec3 point_m = Vec3::Zero();    ///< contact point on the arm's surface, base frame
  Vec3 normal = Vec3::UnitX();    ///< n
  double normal_speed_m_s = 0.0;  ///< v_n
  double arm_speed_m_s = 0.0;     ///< v_arm(p) . n (the arm's share of v_n)
  double robot_mass_kg =
      0.0;  ///< m_R; NaN without inertias or with M(q) singular; +inf: no joint moves p along n
  BodyRegion region = BodyRegion::kHand;
  double body_mass_kg = 0.0;     ///< m_H of the region
  double reduced_mass_kg = 0.0;  ///< mu; NaN with m_R
  double energy_j = 0.0;         ///< E; NaN with m_R
  double energy_limit_j = 0.0;   ///< the region's transient limit (body_region.hpp)
  bool within_limit = false;     ///< E <= the limit (false when E is unknown: see energy_known)
  bool energy_known = false;     ///< E is finite (the robot has inertias and M(q) is positive definite)
  double vsj_alignment = 0.0;    ///< a_vsj; NaN without a VSJ or when it does not move p
  double vsj_compliance_m_per_n = 0.0;  ///< C_vsj; NaN also without a VSJ stiffness
};

/// The contact between the arm at `frames` (joint velocities `qdot`) and the obstacles of
/// `scenario` at time t: the obstacle and capsule of smallest signed distance, the capsule axis
/// point deepest in that obstacle (golden section along the segment: the obstacle's distance
/// field is convex), n the obstacle's outward normal there reversed, p on the capsule surface
/// along n. valid is false when the scenario has no obstacle or the robot no capsule. Every
/// field follows the definitions above; region is the obstacle's body_region.
ContactMetrics measure_contact(const Scenario& scenario, double t_s, const RobotModel& robot,
                               const LinkFrames& frames, const JointVec& qdot) noexcept;

}  // namespace proxguard
