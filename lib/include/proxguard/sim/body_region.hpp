// Body regions of ISO/TS 15066:2016 that a simulated obstacle can stand for, with the
// biomechanical values the contact-hardness estimate compares against (Annex A):
//   effective mass m_H           Table A.3 (kg)
//   effective spring constant K  Table A.3 (N/mm, stored in N/m)
//   maximum permissible force    Table A.2, quasi-static contact (N); transient contact allows
//                                2x that value; none at the head (the TS permits no transient
//                                contact with the skull, forehead or face: limit 0)
//   transferred energy limit     E_max = F_transient^2 / (2 K) (the energy a spring of constant K
//                                stores at the permissible force)
// m_H, K and the quasi-static forces are the standard's for the region named in `iso_region`;
// the factor 2 and the head's 0 are this project's reading of its transient-contact rule. Check
// them against your copy of the standard before relying on them for a risk assessment.
// Real-time safety: every function here is real-time safe (a constant table, no allocation).
// Sources and use: docs/evaluation.md, "Contact hardness".
#pragma once

#include <optional>
#include <string_view>

namespace proxguard {

enum class BodyRegion { kHand, kForearm, kUpperArm, kChest, kHead };
inline constexpr int kNumBodyRegions = 5;

struct BodyRegionLimits {
  BodyRegion region;
  const char* name;        ///< "hand", "forearm", "upper_arm", "chest", "head" (scenario files, JSON)
  const char* iso_region;  ///< the ISO/TS 15066 body region whose values these are
  double effective_mass_kg;
  double spring_constant_n_per_m;
  double quasi_static_force_n;
  double transient_force_n;  ///< the force limit of a transient contact
  double energy_limit_j;     ///< transient_force_n^2 / (2 spring_constant_n_per_m)
};

/// The table row of `region`. Real-time safe.
const BodyRegionLimits& body_region_limits(BodyRegion region) noexcept;

/// The region's name (BodyRegionLimits::name). Real-time safe.
const char* to_string(BodyRegion region) noexcept;

/// The region named `name` (one of the names above); nullopt otherwise. Real-time safe.
std::optional<BodyRegion> parse_body_region(std::string_view name) noexcept;

}  // namespace proxguard
