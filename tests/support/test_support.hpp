// Helpers shared by the tests: where the real recordings are, temporary folders.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace proxguard::test {

/// Folder of the real recordings: $PROXGUARD_DATA, else ../shared/data next to the checkout.
inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("PROXGUARD_DATA"); env != nullptr && *env != '\0') return env;
  return PROXGUARD_DATA_DEFAULT;
}

/// Path of a file under the data folder, or empty when it is absent.
inline std::filesystem::path data_file(const std::string& relative) {
  auto p = data_dir() / relative;
  return std::filesystem::exists(p) ? p : std::filesystem::path{};
}

/// The checkout (for config/robots/... in tests).
inline std::filesystem::path source_dir() { return PROXGUARD_SOURCE_DIR; }
inline std::filesystem::path binary_dir() { return PROXGUARD_BINARY_DIR; }

/// A fresh temporary folder removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("proxguard-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace proxguard::test

/// Skip the current test with a clear message when a real-data file is missing.
#define PROXGUARD_REQUIRE_DATA(var, relative)                                                          \
  const std::filesystem::path var = ::proxguard::test::data_file(relative);                            \
  if (var.empty()) {                                                                                   \
    GTEST_SKIP() << "real data " << (relative) << " not found under " << ::proxguard::test::data_dir() \
                 << " (set PROXGUARD_DATA)";                                                           \
  }
