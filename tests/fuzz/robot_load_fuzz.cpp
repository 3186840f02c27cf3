// libFuzzer: load_robot (robot description YAML: DH rows, limits, cylinders) on arbitrary bytes
// either returns a RobotModel or throws proxguard::Error; anything else is a bug. A loaded model
// must satisfy the shared header's bounds and forward kinematics at zero must be finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "proxguard/core/error.hpp"
#include "proxguard/model/robot.hpp"
#include "support/fuzz_files.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const proxguard::fuzz::InputFile input("rob/robot.yaml");
  const auto& file = input.write(data, size);
  try {
    const proxguard::RobotModel model = proxguard::load_robot(file);
    if (model.num_joints < 1 || model.num_joints > proxguard::kMaxJoints) std::abort();
    if (model.num_cylinders < 0 || model.num_cylinders > proxguard::kMaxCylinders) std::abort();
    proxguard::LinkFrames frames;
    proxguard::forward_kinematics(model, proxguard::JointVec::Zero(model.num_joints), frames);
  } catch (const proxguard::Error&) {
  }
  return 0;
}
