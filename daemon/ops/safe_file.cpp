// New files and folders for client requests (see safe_file.hpp).
#include "ops/safe_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "proxguard/core/error.hpp"

namespace proxguard::daemon {
namespace {

std::string reason(int err) {
  switch (err) {
    case EEXIST:
      return "exists: refusing to replace it (give a new file name)";
    case ELOOP:
      return "is a symbolic link: refused";
    case ENOENT:
      return "its folder does not exist";
    default:
      return std::strerror(err);
  }
}

}  // namespace

NewFile::NewFile(std::filesystem::path path, const std::string& what) : path_(std::move(path)) {
  const std::string where = what + " " + path_.string() + ": ";
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(where + reason(errno));
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(where + "is not a regular file: refused");
  }
  dev_ = st.st_dev;
  ino_ = st.st_ino;
}

NewFile::~NewFile() { discard(); }

std::filesystem::path NewFile::write_path() const { return "/proc/self/fd/" + std::to_string(fd_); }

void NewFile::commit() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void NewFile::discard() {
  if (fd_ < 0) return;
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0 && st.st_dev == dev_ && st.st_ino == ino_) ::unlink(path_.c_str());
  ::close(fd_);
  fd_ = -1;
}

void create_new_directory(const std::filesystem::path& path, const std::string& what) {
  if (::mkdir(path.c_str(), 0750) != 0) throw InputError(what + " " + path.string() + ": " + reason(errno));
}

}  // namespace proxguard::daemon
