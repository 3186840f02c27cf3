// New files and folders for client requests (daemon/ops/safe_file.hpp): an existing file, a
// symbolic link (to a file, to a folder, dangling) and a FIFO are refused without blocking and
// left as they were; a discarded file is removed, a committed one stays.
#include "ops/safe_file.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "proxguard/core/error.hpp"
#include "support/test_support.hpp"

using proxguard::daemon::create_new_directory;
using proxguard::daemon::NewFile;
using proxguard::test::TempDir;
namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

mode_t umask_now() {
  const mode_t m = ::umask(0);
  ::umask(m);
  return m;
}

std::string refusal(const fs::path& p) {
  try {
    NewFile f(p, "snapshot --png");
  } catch (const proxguard::InputError& e) {
    return e.what();
  }
  return "not refused";
}

}  // namespace

TEST(SafeFile, WritesANewFileThroughItsDescriptorAndKeepsItOnCommit) {
  TempDir d;
  const fs::path p = d.path() / "snap.png";
  {
    NewFile f(p, "snapshot --png");
    std::ofstream(f.write_path()) << "PNG";
    f.commit();
  }
  EXPECT_EQ(read(p), "PNG");
  struct stat st {};
  ASSERT_EQ(::stat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0644U & ~static_cast<unsigned>(umask_now()));
}

TEST(SafeFile, ADiscardedFileIsRemoved) {
  TempDir d;
  const fs::path p = d.path() / "half.ply";
  {
    NewFile f(p, "snapshot --ply");
    std::ofstream(f.write_path()) << "half";
  }  // no commit: an error happened on the way
  EXPECT_FALSE(fs::exists(p));
}

TEST(SafeFile, RefusesExistingFilesSymlinksAndFifosAndLeavesThemAlone) {
  TempDir d;
  const fs::path config = d.path() / "proxguard.yaml";
  std::ofstream(config) << "perception: {kshp: 1.2}\n";
  EXPECT_EQ(refusal(config),
            "snapshot --png " + config.string() + ": exists: refusing to replace it (give a new file name)");
  const fs::path link = d.path() / "link.png";
  fs::create_symlink(config, link);
  EXPECT_NE(refusal(link).find(link.string() + ": exists"), std::string::npos);
  const fs::path dangling = d.path() / "dangling.png";
  fs::create_symlink(d.path() / "nowhere", dangling);
  EXPECT_NE(refusal(dangling).find(": exists"), std::string::npos);
  EXPECT_FALSE(fs::exists(d.path() / "nowhere"));  // not created through the link
  const fs::path fifo = d.path() / "fifo.png";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(refusal(fifo).find(": exists"), std::string::npos);  // and it did not block
  EXPECT_EQ(read(config), "perception: {kshp: 1.2}\n");
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(refusal(d.path() / "no/such/folder.png"),
            "snapshot --png " + (d.path() / "no/such/folder.png").string() + ": its folder does not exist");
}

TEST(SafeFile, CreatesOnlyNewFolders) {
  TempDir d;
  create_new_directory(d.path() / "rec", "record start");
  EXPECT_TRUE(fs::is_directory(d.path() / "rec"));
  EXPECT_THROW(create_new_directory(d.path() / "rec", "record start"), proxguard::InputError);
  fs::create_symlink(d.path() / "rec", d.path() / "link");
  try {
    create_new_directory(d.path() / "link", "record start");
    FAIL() << "a symbolic link was accepted";
  } catch (const proxguard::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("record start " + (d.path() / "link").string() + ": exists"),
              std::string::npos);
  }
}
