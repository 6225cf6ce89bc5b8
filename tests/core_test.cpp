// src/core: AtomicOutput's rule for what a target is (regular file or new
// path: temporary + rename; symbolic link: followed; character device or
// FIFO: written in place and left a device; anything else refused).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "tests/test_support.h"

namespace posetalk {
namespace {

using test::ScratchDir;
namespace fs = std::filesystem;

// The message of the Error `f` throws ("" if none).
template <typename F>
std::string errorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

mode_t modeOf(const std::string& path) {
  struct stat st {};
  return lstat(path.c_str(), &st) == 0 ? st.st_mode : 0;
}

// A device node like /dev/null (1, 3) or /dev/full (1, 7) in a scratch
// folder; false when not root (mknod needs CAP_MKNOD).
bool makeDevice(const std::string& path, int minor) {
  return geteuid() == 0 && mknod(path.c_str(), S_IFCHR | 0666, makedev(1, unsigned(minor))) == 0;
}

// $TMPDIR set to a folder for the test's lifetime, so scratch files can be counted.
class ScopedTmpdir {
 public:
  explicit ScopedTmpdir(const std::string& dir) {
    const char* old = std::getenv("TMPDIR");
    had_ = old != nullptr;
    if (had_) old_ = old;
    setenv("TMPDIR", dir.c_str(), 1);
  }
  ~ScopedTmpdir() {
    if (had_) setenv("TMPDIR", old_.c_str(), 1);
    else unsetenv("TMPDIR");
  }

 private:
  bool had_ = false;
  std::string old_;
};

// Writes `bytes` through an AtomicOutput the way a seeking writer does (its own fopen of temp()).
void writeSeekable(const std::string& path, const std::string& bytes) {
  AtomicOutput out(path, "-o", OutputAccess::Seekable);
  FILE* f = std::fopen(out.temp().c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fseek(f, 0, SEEK_SET);  // a writer that goes back, as the MP4 muxer does
  std::fwrite(bytes.data(), 1, 1, f);
  ASSERT_EQ(std::fclose(f), 0);
  out.commit();
}

TEST(AtomicOutput, ACharacterDeviceIsWrittenInPlaceAndStaysADevice) {
  ScratchDir dir;
  const std::string null = dir / "null", tmp = dir / "tmp";
  if (!makeDevice(null, 3)) GTEST_SKIP() << "mknod needs root";
  fs::create_directories(tmp);
  ScopedTmpdir scoped(tmp);
  writeFileAtomically(null, "sequential bytes");
  EXPECT_TRUE(S_ISCHR(modeOf(null))) << "the device was replaced";
  writeSeekable(null, "bytes of a writer that seeks");
  EXPECT_TRUE(S_ISCHR(modeOf(null))) << "the device was replaced";
  replaceFilesTogether({{null, "one of a set"}, {dir / "beside.txt", "two"}}, {});
  EXPECT_TRUE(S_ISCHR(modeOf(null)));
  EXPECT_EQ(test::readFile(dir / "beside.txt"), "two");
  {
    AtomicOutput uncommitted(null);  // a writer that fails: nothing is removed
  }
  EXPECT_TRUE(S_ISCHR(modeOf(null)));
  EXPECT_TRUE(fs::is_empty(tmp)) << "a seekable writer's scratch file was left in $TMPDIR";
  for (const std::string& name : dir.list()) {
    EXPECT_TRUE(name == "null" || name == "tmp" || name == "beside.txt") << "left: " << name;
  }
}

TEST(AtomicOutput, AFifoIsWrittenInPlace) {
  ScratchDir dir;
  const std::string fifo = dir / "fifo";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0644), 0);
  // A reader first, so opening the FIFO for writing does not wait for one.
  const int reader = open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  auto drain = [&] {
    std::string got;
    char buf[4096];
    for (ssize_t n; (n = read(reader, buf, sizeof buf)) > 0;) got.append(buf, size_t(n));
    return got;
  };
  writeFileAtomically(fifo, "through the pipe");
  EXPECT_EQ(drain(), "through the pipe");
  writeSeekable(fifo, "seekable");
  EXPECT_EQ(drain(), "seekable");
  close(reader);
  EXPECT_TRUE(S_ISFIFO(modeOf(fifo))) << "the FIFO was replaced";
  EXPECT_EQ(dir.list().size(), 1u);
}

TEST(AtomicOutput, ASymbolicLinkIsFollowedAndSurvives) {
  ScratchDir dir;
  fs::create_directories(dir / "data");
  fs::create_directories(dir / "links");
  std::ofstream(dir / "data/table.csv") << "old";
  fs::create_symlink("../data/table.csv", dir / "links/table.csv");  // relative to the link's folder
  fs::create_symlink(dir / "links/table.csv", dir / "chain.csv");    // a link to a link
  writeFileAtomically(dir / "links/table.csv", "new");
  EXPECT_TRUE(S_ISLNK(modeOf(dir / "links/table.csv"))) << "the link was replaced";
  EXPECT_EQ(test::readFile(dir / "data/table.csv"), "new");
  writeSeekable(dir / "chain.csv", "newer");
  EXPECT_TRUE(S_ISLNK(modeOf(dir / "chain.csv")));
  EXPECT_TRUE(S_ISLNK(modeOf(dir / "links/table.csv")));
  EXPECT_EQ(test::readFile(dir / "data/table.csv"), "newer");
  // A dangling link makes the file it points to (and its folder).
  fs::create_symlink("made/later.csv", dir / "dangling.csv");
  writeFileAtomically(dir / "dangling.csv", "made");
  EXPECT_TRUE(S_ISLNK(modeOf(dir / "dangling.csv")));
  EXPECT_EQ(test::readFile(dir / "made/later.csv"), "made");
  // A failed write through a link leaves the link and the old file.
  {
    AtomicOutput failed(dir / "chain.csv");
  }
  EXPECT_EQ(test::readFile(dir / "data/table.csv"), "newer");
  for (const std::string& folder : {dir.path(), dir / "data", dir / "links", dir / "made"}) {
    for (const auto& e : fs::directory_iterator(folder)) {
      EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "left: " << e.path();
    }
  }
}

TEST(AtomicOutput, AFullDeviceIsOneError) {
  ScratchDir dir;
  const std::string full = dir / "full", tmp = dir / "tmp";
  if (!makeDevice(full, 7)) GTEST_SKIP() << "mknod needs root";
  fs::create_directories(tmp);
  ScopedTmpdir scoped(tmp);
  for (const std::string& e : {errorOf([&] { writeFileAtomically(full, std::string(100000, 'x')); }),
                               errorOf([&] { writeSeekable(full, std::string(100000, 'x')); })}) {
    EXPECT_NE(e.find(full), std::string::npos) << e;
    EXPECT_NE(e.find("No space left on device"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  EXPECT_TRUE(S_ISCHR(modeOf(full)));
  EXPECT_TRUE(fs::is_empty(tmp));
}

TEST(AtomicOutput, SocketsFoldersAndBlockDevicesAreRefused) {
  ScratchDir dir;
  const std::string sock = dir / "s.sock";
  const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(sock.size(), sizeof addr.sun_path);
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", sock.c_str());
  ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  EXPECT_NE(errorOf([&] { writeFileAtomically(sock, "x"); }).find("-o " + sock + ": is a socket"), std::string::npos);
  EXPECT_NE(errorOf([&] { AtomicOutput out(sock, "--out"); }).find("--out " + sock + ": is a socket"), std::string::npos);
  close(fd);
  EXPECT_TRUE(S_ISSOCK(modeOf(sock)));
  fs::create_directories(dir / "folder");
  EXPECT_NE(errorOf([&] { writeFileAtomically(dir / "folder", "x"); }).find(dir / "folder: is a folder"), std::string::npos);
  fs::create_symlink(dir / "folder", dir / "to-folder");
  EXPECT_NE(errorOf([&] { writeFileAtomically(dir / "to-folder", "x"); }).find("is a folder"), std::string::npos);
  EXPECT_TRUE(S_ISLNK(modeOf(dir / "to-folder")));
  if (geteuid() == 0) {
    const std::string block = dir / "block";
    ASSERT_EQ(mknod(block.c_str(), S_IFBLK | 0600, makedev(7, 200)), 0);
    EXPECT_NE(errorOf([&] { writeFileAtomically(block, "x"); }).find(block + ": is a block device"), std::string::npos);
    EXPECT_TRUE(S_ISBLK(modeOf(block)));
  }
  for (const std::string& name : dir.list()) EXPECT_EQ(name.find(".tmp"), std::string::npos) << "left: " << name;
}

TEST(AtomicOutput, ARegularFileIsReplacedOnlyOnCommit) {
  ScratchDir dir;
  const std::string path = dir / "out.bin";
  std::ofstream(path) << "old";
  {
    AtomicOutput out(path);
    std::ofstream(out.temp()) << "half";
    EXPECT_EQ(test::readFile(path), "old");
  }
  EXPECT_EQ(test::readFile(path), "old");
  writeSeekable(path, "new");
  EXPECT_EQ(test::readFile(path), "new");
  EXPECT_EQ(dir.list().size(), 1u);
  // Folders made for an output that never comes are removed again.
  {
    AtomicOutput out(dir / "a/b/c.bin");
    EXPECT_TRUE(fs::is_directory(dir / "a/b"));
  }
  EXPECT_FALSE(fs::exists(dir / "a"));
}

}  // namespace
}  // namespace posetalk
