// ISO/TS 15066 body-region values. See body_region.hpp.
#include "proxguard/sim/body_region.hpp"

#include <array>

namespace proxguard {

namespace {

constexpr BodyRegionLimits row(BodyRegion r, const char* name, const char* iso, double mass_kg,
                               double k_n_per_mm, double force_n, double transient_factor) {
  const double k = k_n_per_mm * 1000.0;
  const double f = transient_factor * force_n;
  return BodyRegionLimits{r, name, iso, mass_kg, k, force_n, f, f * f / (2.0 * k)};
}

// Table A.3 (m_H, K) and Table A.2 (quasi-static force) of ISO/TS 15066:2016.
constexpr std::array<BodyRegionLimits, kNumBodyRegions> kTable = {
    row(BodyRegion::kHand, "hand", "hands and fingers", 0.6, 75.0, 140.0, 2.0),
    row(BodyRegion::kForearm, "forearm", "lower arms and wrist joints", 2.0, 40.0, 160.0, 2.0),
    row(BodyRegion::kUpperArm, "upper_arm", "upper arms and elbow joints", 3.0, 30.0, 150.0, 2.0),
    row(BodyRegion::kChest, "chest", "chest", 40.0, 25.0, 140.0, 2.0),
    // The head: ISO/TS 15066 permits no transient contact with the skull, forehead or face,
    // so its transient force limit, and with it the energy limit, is 0 (any energy is above).
    row(BodyRegion::kHead, "head", "skull and forehead", 4.4, 150.0, 130.0, 0.0),
};

}  // namespace

const BodyRegionLimits& body_region_limits(BodyRegion region) noexcept {
  return kTable[static_cast<std::size_t>(region)];
}

const char* to_string(BodyRegion region) noexcept { return body_region_limits(region).name; }

std::optional<BodyRegion> parse_body_region(std::string_view name) noexcept {
  for (const auto& r : kTable)
    if (name == r.name) return r.region;
  return std::nullopt;
}

}  // namespace proxguard
