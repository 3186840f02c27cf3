// The configuration a running cell uses: the YAML file, then (when sensor.source is sim) what
// the scenario fixes about the cell — initial joints as robot.home, its sensor pose, its task
// constraint and its config overrides — then the command line's --set overrides, which win.
// proxguardd and proxguard-pxi-sim both load their config this way, so the simulated PXI starts
// where the daemon's controller expects the arm. Not real-time safe; throws ConfigError.
#pragma once

#include <filesystem>
#include <vector>

#include "proxguard/config/config.hpp"

namespace proxguard {

/// load_config(file, scenario overrides + overrides) when the result has sensor.source sim,
/// else load_config(file, overrides).
Config load_effective_config(const std::filesystem::path& file, const std::vector<Override>& overrides);

}  // namespace proxguard
