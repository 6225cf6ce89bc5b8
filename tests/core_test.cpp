// src/core: AtomicOutput's rule for what a target is (regular file or new
// path: temporary + rename; symbolic link: followed; character device or
// FIFO: written in place and left a device; anything else refused), and the
// rule for inputs (regular files only; an NPY's shape checked against the
// file's size before anything is allocated).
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
#include "src/core/input_file.h"
#include "src/core/npy.h"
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

// --- inputs: regular files only, and NPY shapes checked before allocating ---------------

namespace posetalk {
namespace {

TEST(InputFile, NamesWhatThePathIsInstead) {
  ScratchDir dir;
  std::ofstream(dir / "ok.csv") << "12345";
  EXPECT_EQ(requireRegularFile(dir / "ok.csv", "pose CSV"), 5u);
  fs::create_symlink(dir / "ok.csv", dir / "link.csv");
  EXPECT_EQ(requireRegularFile(dir / "link.csv", "pose CSV"), 5u);  // links are followed
  EXPECT_EQ(readRegularFile(dir / "link.csv"), "12345");
  fs::create_directories(dir / "folder");
  ASSERT_EQ(mkfifo((dir / "fifo").c_str(), 0644), 0);
  fs::create_symlink("/dev/zero", dir / "zero.csv");
  struct Case {
    std::string path, words;
  };
  for (const Case& c : std::vector<Case>{
           {dir / "none.csv", dir / "none.csv: no such pose CSV"},
           {dir / "ok.csv/x", dir / "ok.csv/x: no such pose CSV"},
           {dir / "folder", dir / "folder: is a folder, expected a pose CSV"},
           {dir / "fifo", dir / "fifo: is a FIFO (not a regular file), expected a pose CSV"},
           {"/dev/zero", "/dev/zero: is a character device (not a regular file), expected a pose CSV"},
           {dir / "zero.csv", dir / "zero.csv: is a character device"},
       }) {
    const std::string e = errorOf([&] { requireRegularFile(c.path, "pose CSV"); });
    EXPECT_NE(e.find(c.words), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  EXPECT_EQ(errorOf([&] { readRegularFile(dir / "fifo", "OBJ file"); }), dir / "fifo: is a FIFO (not a regular file), expected an OBJ file");
  EXPECT_EQ(errorOf([&] { requireRegularFile("/dev/zero", "speaker style file", "--style"); }),
            "--style /dev/zero: is a character device (not a regular file), expected a speaker style file");
  EXPECT_EQ(errorOf([&] { requireRegularFile(dir / "folder", "image file", "s.json: background"); }),
            "s.json: background: " + dir / "folder" + ": is a folder, expected an image file");
}

// A .npy file with this header text (padded as numpy pads it) and these data bytes.
std::string npyWithHeader(const std::string& dict, const std::string& data) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string b("\x93NUMPY\x01\x00", 8);
  b += char(header.size() & 0xff);
  b += char(header.size() >> 8);
  return b + header + data;
}

TEST(Npy, ReadsWhatItWrites) {
  ScratchDir dir;
  const std::vector<float> v = {1, 2, 3, 4, 5, 6};
  writeNpy(dir / "a.npy", v.data(), {2, 3});
  NpyArray a = readNpy(dir / "a.npy");
  EXPECT_EQ(a.shape, (std::vector<size_t>{2, 3}));
  EXPECT_EQ(a.data, v);
  writeNpy(dir / "b.npy", v.data(), {6});
  EXPECT_EQ(readNpy(dir / "b.npy").shape, (std::vector<size_t>{6}));
  const std::string four(reinterpret_cast<const char*>(v.data()), 4);
  std::ofstream(dir / "s.npy", std::ios::binary) << npyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (), }", four);
  EXPECT_EQ(readNpy(dir / "s.npy").data, std::vector<float>{1});
  std::ofstream(dir / "sp.npy", std::ios::binary)
      << npyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': ( 1 , 1 , ), }", four);
  EXPECT_EQ(readNpy(dir / "sp.npy").shape, (std::vector<size_t>{1, 1}));
}

TEST(Npy, AbsurdShapesAreOneLineBeforeAnythingIsAllocated) {
  ScratchDir dir;
  const std::string twoFloats(8, '\0');
  struct Case {
    std::string shape, words;
  };
  for (const Case& c : std::vector<Case>{
           {"(2576980378, 0)", "its header's shape (2576980378, 0) holds no values"},
           {"(-43, 70)", "its header's shape (-43, 70) is not a list of whole numbers"},
           {"(99999999999999999999, 3)", "its header promises more than 18446744073709551615 values (shape (99999999999999999999, 3)) but the file holds 2"},
           {"(4294967296, 4294967296, 2)", "its header promises more than 18446744073709551615 values"},
           {"(1000000, 70)", "its header promises 70000000 values but the file holds 2"},
           {"(3,)", "its header promises 3 values but the file holds 2"},
           {"(2.5, 3)", "is not a list of whole numbers"},
           {"(, 3)", "is not a list of whole numbers"},
           {"(0x10,)", "is not a list of whole numbers"},
       }) {
    const std::string path = dir / "bad.npy";
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        << npyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': " + c.shape + ", }", twoFloats);
    const std::string e = errorOf([&] { readNpy(path); });
    EXPECT_EQ(e.rfind(path + ": ", 0), 0u) << e;
    EXPECT_NE(e.find(c.words), std::string::npos) << c.shape << ": " << e;
  }
  // A header longer than numpy itself reads.
  std::ofstream(dir / "long.npy", std::ios::binary)
      << npyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), " + std::string(20000, ' ') + "}", twoFloats);
  EXPECT_NE(errorOf([&] { readNpy(dir / "long.npy"); }).find("header is 20"), std::string::npos);
}

TEST(Npy, DevicesFifosAndFoldersAreOneLine) {
  ScratchDir dir;
  ASSERT_EQ(mkfifo((dir / "fifo.npy").c_str(), 0644), 0);  // no writer: opening it would wait forever
  fs::create_directories(dir / "folder.npy");
  EXPECT_EQ(errorOf([&] { readNpy("/dev/zero"); }), "/dev/zero: is a character device (not a regular file), expected a .npy file");
  EXPECT_EQ(errorOf([&] { readNpy(dir / "fifo.npy"); }), dir / "fifo.npy: is a FIFO (not a regular file), expected a .npy file");
  EXPECT_EQ(errorOf([&] { readNpy(dir / "folder.npy"); }), dir / "folder.npy: is a folder, expected a .npy file");
  EXPECT_EQ(errorOf([&] { readNpy(dir / "none.npy"); }), dir / "none.npy: no such .npy file");
}

}  // namespace
}  // namespace posetalk
