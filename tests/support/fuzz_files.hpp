// Shared by the file-based fuzzers: the loaders under test take a path, so each input is written
// to a file in a private directory (on /dev/shm when present, i.e. in memory) that mirrors the
// repository's config/ layout: <dir>/config/robots and <dir>/config/scenarios are symlinks to the
// source tree's, so relative references in a fuzzed file (robots/ss-arm-1.yaml,
// ../robots/ss-arm-1.yaml) resolve as they do for the real files.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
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

/// The file <config_dir()>/<relative> that each execution's input is written to. The file is
/// created and kept open once per process; write() replaces its content with one pwrite and one
/// ftruncate (no directory walk, no open/close per execution). The loader under test still
/// opens and reads the file by path, as in production.
class InputFile {
 public:
  explicit InputFile(const std::string& relative) : path_(config_dir() / relative) {
    std::filesystem::create_directories(path_.parent_path());
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd_ < 0) std::abort();
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  ~InputFile() { ::close(fd_); }

  /// Replaces the file's content with data[0, size) and returns its path.
  const std::filesystem::path& write(const std::uint8_t* data, std::size_t size) const {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) std::abort();
      done += static_cast<std::size_t>(n);
    }
    if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) std::abort();
    return path_;
  }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace proxguard::fuzz
