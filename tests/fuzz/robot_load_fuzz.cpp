// libFuzzer: load_robot (robot description YAML: DH rows, limits, cylinders) on arbitrary bytes
// either returns a RobotModel or throws proxguard::Error; anything else is a bug. A loaded model
// must satisfy the shared header's bounds (joint, cylinder and capsule counts, finite limits with
// min < max, home within them), and forward kinematics must be finite (std::isfinite on every
// element of every link frame, the flange and the tool) at home, at both limits and at 16 joint
// vectors drawn uniformly within the limits (seeded by the input, so a failure reproduces).
// With link inertias, the effective mass at the last link's origin (dynamics.hpp) is never
// negative or zero: NaN (M not positive definite), +inf (rigid direction) or > 0.
// There is no robot-description writer, so there is no dump/load round trip here.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <random>

#include "proxguard/core/error.hpp"
#include "proxguard/model/dynamics.hpp"
#include "proxguard/model/robot.hpp"
#include "support/fuzz_files.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

void check_finite(const proxguard::Iso3& t) {
  const auto& m = t.matrix();
  for (Eigen::Index r = 0; r < 4; ++r) {
    for (Eigen::Index c = 0; c < 4; ++c) check(std::isfinite(m(r, c)));
  }
}

void check_fk(const proxguard::RobotModel& model, const proxguard::JointVec& q) {
  proxguard::LinkFrames frames;
  proxguard::forward_kinematics(model, q, frames);
  check(frames.num_joints == model.num_joints);
  for (int i = 0; i <= model.num_joints; ++i) check_finite(frames.frames[static_cast<std::size_t>(i)]);
  check_finite(frames.flange);
  check_finite(frames.tool);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const proxguard::fuzz::InputFile input("rob/robot.yaml");
  const auto& file = input.write(data, size);
  proxguard::RobotModel model;
  try {
    model = proxguard::load_robot(file);
  } catch (const proxguard::Error&) {
    return 0;  // rejected with a message: the expected outcome for bad input
  }
  const int n = model.num_joints;
  check(n >= 1 && n <= proxguard::kMaxJoints);
  check(model.num_cylinders >= 0 && model.num_cylinders <= proxguard::kMaxCylinders);
  check(model.num_capsules >= 0 && model.num_capsules <= proxguard::kMaxCapsules);
  check(model.home.size() == n);
  proxguard::JointVec lo(n), hi(n);
  for (int i = 0; i < n; ++i) {
    const auto& l = model.limits[static_cast<std::size_t>(i)];
    check(std::isfinite(l.position_min_rad) && std::isfinite(l.position_max_rad));
    check(l.position_min_rad < l.position_max_rad);
    check(model.home(i) >= l.position_min_rad && model.home(i) <= l.position_max_rad);
    lo(i) = l.position_min_rad;
    hi(i) = l.position_max_rad;
  }
  check_fk(model, model.home);
  check_fk(model, lo);
  check_fk(model, hi);
  std::uint32_t seed = 2166136261U;
  for (std::size_t i = 0; i < size; ++i) seed = (seed ^ data[i]) * 16777619U;
  std::mt19937 rng(seed);
  for (int k = 0; k < 16; ++k) {
    proxguard::JointVec q(n);
    for (int i = 0; i < n; ++i) {
      const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
      q(i) = lo(i) + u * (hi(i) - lo(i));
      if (!(q(i) <= hi(i))) q(i) = hi(i);  // hi - lo may overflow to inf for huge limits
    }
    check_fk(model, q);
  }
  if (model.has_inertia) {
    proxguard::LinkFrames frames;
    proxguard::forward_kinematics(model, model.home, frames);
    const auto& tip = frames.frames[static_cast<std::size_t>(n)];
    for (const auto& u : {proxguard::Vec3::UnitX(), proxguard::Vec3::UnitY(), proxguard::Vec3::UnitZ()}) {
      const double m = proxguard::effective_mass(model, frames, n, tip.translation(), u);
      check(std::isnan(m) || m > 0.0);
    }
  }
  return 0;
}
