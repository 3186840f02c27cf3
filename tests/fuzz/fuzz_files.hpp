// Shared by the file-based fuzzers: the loaders under test take a path, so each input is written
// to a file in a private directory (on /dev/shm when present, i.e. in memory) that mirrors the
// repository's config/ layout: <dir>/config/robots and <dir>/config/scenarios are symlinks to the
// source tree's, so relative references in a fuzzed file (robots/ss-arm-1.yaml,
// ../robots/ss-arm-1.yaml) resolve as they do for the real files.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace proxguard::fuzz {

/// <dir>/config, created once per process (never removed: libFuzzer exits via _exit).
inline const std::filesystem::path& config_dir() {
  static const std::filesystem::path dir = [] {
    const char* base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string templ = std::string(base) + "/proxguard-fuzz-XXXXXX";
    if (mkdtemp(templ.data()) == nullptr) std::abort();
    const std::filesystem::path config = std::filesystem::path(templ) / "config";
    std::filesystem::create_directories(config);
    const std::filesystem::path src = std::filesystem::path(PROXGUARD_SOURCE_DIR) / "config";
    std::filesystem::create_directory_symlink(src / "robots", config / "robots");
    std::filesystem::create_directory_symlink(src / "scenarios", config / "scenarios");
    return config;
  }();
  return dir;
}

/// Writes the input to <config_dir()>/<relative> and returns that path.
inline std::filesystem::path write_input(const std::string& relative, const std::uint8_t* data,
                                         std::size_t size) {
  const std::filesystem::path file = config_dir() / relative;
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();
  return file;
}

}  // namespace proxguard::fuzz
