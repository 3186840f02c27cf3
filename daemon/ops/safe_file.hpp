// Files and folders the daemon creates for a client's request (`snapshot --png/--ply`, `record
// start DIR`). The daemon may have rights the client lacks, so a target is only ever a new
// path: never an existing file (nothing is overwritten), never through a symbolic link in the
// last component (O_NOFOLLOW), never a FIFO or a device (O_EXCL refuses every existing path;
// fstat then checks the result is a regular file). The open never blocks (O_NONBLOCK: a FIFO
// cannot hold the control-socket thread). Not real-time safe: control-socket thread only.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>

namespace proxguard::daemon {

/// A new regular file, removed again unless commit() is called (no half-written file stays).
class NewFile {
 public:
  /// open(O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0644) and fstat.
  /// Throws InputError "<what> <path>: <reason>" (exists, a symbolic link, no such folder,
  /// permission denied, not a regular file).
  NewFile(std::filesystem::path path, const std::string& what);
  ~NewFile();  ///< discard() unless committed
  NewFile(const NewFile&) = delete;
  NewFile& operator=(const NewFile&) = delete;

  /// A name that reaches exactly the opened file (/proc/self/fd/N), for writers that take a
  /// path: whatever happens to `path` meanwhile, they write into the file created here.
  [[nodiscard]] std::filesystem::path write_path() const;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  void commit();   ///< keep the file and close it
  void discard();  ///< close it and remove `path` when it is still the file created here

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  dev_t dev_ = 0;
  ino_t ino_ = 0;
};

/// mkdir(path, 0750) of a new folder (its parent must exist; an existing path, a symbolic
/// link included, is refused). Throws InputError "<what> <path>: <reason>".
void create_new_directory(const std::filesystem::path& path, const std::string& what);

}  // namespace proxguard::daemon
