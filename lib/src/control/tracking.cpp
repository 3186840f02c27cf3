#include "proxguard/control/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace proxguard {
namespace {

// max_j |a_j - b_j|, +inf when the sizes differ or any value is not finite.
double max_abs_difference(const JointVec& a, const JointVec& b) noexcept {
  if (a.size() != b.size() || a.size() == 0) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (int j = 0; j < a.size(); ++j) {
    const double d = std::abs(a[j] - b[j]);
    if (!std::isfinite(d)) return std::numeric_limits<double>::infinity();
    m = std::max(m, d);
  }
  return m;
}

}  // namespace

bool TrackingSupervisor::update(const JointVec& q_commanded, const JointVec& q_measured,
                                bool commanding) noexcept {
  if (faulted_) {
    // Held: wait until the arm is at rest (the PXI's braking phase is over).
    const double moved = have_previous_ ? max_abs_difference(q_measured, previous_measured_)
                                        : std::numeric_limits<double>::infinity();
    still_ = moved <= params_.settle_rad ? still_ + 1 : 0;
    if (still_ >= params_.settle_frames) {
      faulted_ = false;
      over_ = 0;
      still_ = 0;
    }
  } else if (commanding) {
    error_rad_ = max_abs_difference(q_commanded, q_measured);
    if (error_rad_ > max_error_seen_rad_) max_error_seen_rad_ = error_rad_;
    over_ = error_rad_ > params_.max_error_rad ? over_ + 1 : 0;
    if (over_ >= params_.fault_frames) {
      faulted_ = true;
      ++faults_;
      still_ = 0;
    }
  } else {
    over_ = 0;
  }
  have_previous_ = q_measured.allFinite();
  if (have_previous_) previous_measured_ = q_measured;
  return faulted_;
}

void TrackingSupervisor::reset() noexcept {
  faulted_ = false;
  over_ = 0;
  still_ = 0;
  have_previous_ = false;
  error_rad_ = 0.0;
}

}  // namespace proxguard
