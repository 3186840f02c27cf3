// libFuzzer: load_scenario (obstacle paths, initial joints, overrides, robot reference) on
// arbitrary bytes either returns a Scenario or throws proxguard::Error; anything else is a bug.
// A loaded scenario's obstacle positions and its task's nominal pose must be finite over its
// duration.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "proxguard/core/error.hpp"
#include "proxguard/sim/scenario.hpp"
#include "support/fuzz_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const proxguard::fuzz::InputFile input("scn/scenario.yaml");
  const auto& file = input.write(data, size);
  try {
    const proxguard::Scenario scenario = proxguard::load_scenario(file);
    for (const auto& obstacle : scenario.obstacles) {
      for (double t_s = 0.0; t_s <= scenario.duration_s; t_s += scenario.duration_s / 8.0 + 1e-3) {
        if (!proxguard::obstacle_position(obstacle, t_s).allFinite()) std::abort();
      }
    }
    const proxguard::JointVec q_start = proxguard::JointVec::Zero(proxguard::kMaxJoints);
    proxguard::JointVec q;
    for (double t_s = -1.0; t_s <= scenario.duration_s + 1.0; t_s += scenario.duration_s / 8.0 + 1e-3) {
      proxguard::task_nominal(scenario, q_start, t_s, q);
      if (!q.allFinite()) std::abort();
    }
  } catch (const proxguard::Error&) {
  }
  return 0;
}
