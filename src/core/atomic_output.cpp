#include "src/core/atomic_output.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <vector>

#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {
namespace {

// A fixed table the signal handler can walk without locks or allocation.
constexpr int kSlots = 64;
constexpr int kPathMax = 4096;
char g_paths[kSlots][kPathMax];
std::atomic<bool> g_used[kSlots];     // the slot's path is complete and live
std::atomic<bool> g_claimed[kSlots];  // the slot is taken

int registerTemp(const std::string& path) {
  if (path.size() >= static_cast<size_t>(kPathMax)) return -1;
  // Claim a slot, then fill it, then publish it: the signal handler only
  // reads slots whose path is complete.
  for (int i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (g_claimed[i].compare_exchange_strong(expected, true)) {
      std::memcpy(g_paths[i], path.c_str(), path.size() + 1);
      g_used[i].store(true);
      return i;
    }
  }
  return -1;  // table full: the file is still removed by the destructor
}

void unregisterTemp(int slot) {
  if (slot < 0) return;
  g_used[slot].store(false);
  g_claimed[slot].store(false);
}

// Creates `path` (O_EXCL: never an existing file or link) with its name
// already in the registry, so that a signal arriving at any moment, on any
// thread, finds every file this process made: registering after open() left
// a file behind when the signal came between the two (a busy machine can
// preempt the thread right there). A name registered but not yet created
// costs the handler one failed unlink. Returns false with errno set if the
// file cannot be made; `slot` is then -1.
bool createRegistered(const std::string& path, int& slot) {
  slot = registerTemp(path);
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int error = errno;
    unregisterTemp(slot);
    slot = -1;
    errno = error;
    return false;
  }
  close(fd);
  return true;
}

extern "C" void removeTempsAndExit(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (g_used[i].load()) unlink(g_paths[i]);
  }
  _exit(128 + sig);
}

}  // namespace

namespace {

// The file `path` names once symbolic links in its last component are
// followed (a relative link is relative to the link's folder; the kernel
// resolves the parents as usual). A dangling link gives the path it points
// to, which is then made.
std::string followLinks(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  std::string at = path;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat st {};
    if (lstat(at.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return at;
    std::error_code ec;
    const fs::path to = fs::read_symlink(at, ec);
    if (ec) fail("{} {}: cannot read the symbolic link {}: {}", option, path, at, ec.message());
    at = (to.is_absolute() ? to : fs::path(at).parent_path() / to).string();
  }
  fail("{} {}: too many levels of symbolic links", option, path);
}

}  // namespace

AtomicOutput::AtomicOutput(const std::string& target, const std::string& option, OutputAccess how)
    : target_(target), option_(option) {
  namespace fs = std::filesystem;
  if (target.empty()) fail("{}: the output path is empty", option);
  struct stat st {};
  if (stat(target.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) fail("{} {}: is a folder, expected a file name", option, target);
    if (!S_ISCHR(st.st_mode) && !S_ISFIFO(st.st_mode)) {
      fail("{} {}: is {}; expected a file name, a FIFO or a character device such as /dev/null", option, target,
           fileKind(st.st_mode));
    }
    // A device or FIFO is written where it is (open() follows any links,
    // /proc/self/fd's too): never renamed over, never removed.
    if (access(target.c_str(), W_OK) != 0) fail("{} {}: cannot be written: {}", option, target, std::strerror(errno));
    device_ = true;
    final_ = target;
    if (how == OutputAccess::Seekable) {
      const std::string ext = fs::path(target).extension().string();
      scratch_ = std::make_unique<TemporaryFile>("posetalk-output", ext.size() < 16 ? ext : "");
      temp_ = scratch_->path();
    } else {
      temp_ = target;
    }
    return;
  }
  // A regular file or a new path, perhaps through symbolic links.
  final_ = followLinks(target, option);
  std::error_code ec;
  if (fs::is_directory(final_, ec)) fail("{} {}: is a folder, expected a file name", option, target);
  fs::path p(final_);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  madeFolders_ = makeFolders(dir.string(), option, target);

  static std::atomic<unsigned> counter{0};
  std::string name = p.filename().string();
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string candidate = (dir / fmt::format(".{}.{}-{}.tmp", name, getpid(), counter++)).string();
    if (createRegistered(candidate, slot_)) {
      temp_ = candidate;
      return;
    }
    if (errno != EEXIST) {
      fail("{} {}: cannot write to folder {}: {}", option, target, dir.string(),
           std::strerror(errno));
    }
  }
  fail("{} {}: cannot create a temporary file in {}", option, target, dir.string());
}

AtomicOutput::~AtomicOutput() {
  if (device_) return;  // the device is never removed; scratch_ removes itself
  if (!committed_ && !temp_.empty()) unlink(temp_.c_str());
  unregisterTemp(slot_);
  // A failed output leaves no folders behind either (rmdir removes only empty ones).
  if (!committed_) {
    for (const std::string& d : madeFolders_) {
      if (rmdir(d.c_str()) != 0) break;
    }
  }
}

std::vector<std::string> makeFolders(const std::string& folder, const std::string& option,
                                     const std::string& target) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = folder.empty() ? fs::path(".") : fs::path(folder);
  if (fs::is_directory(dir, ec)) return {};
  // The missing folders, outermost last; the first that exists must be a folder.
  std::vector<std::string> missing;
  fs::path at = dir.lexically_normal();
  if (!at.empty() && !at.has_filename()) at = at.parent_path();  // "out/" -> "out"
  while (!at.empty() && !fs::exists(fs::symlink_status(at, ec))) {
    missing.push_back(at.string());
    if (!at.has_parent_path() || at.parent_path() == at) break;
    at = at.parent_path();
  }
  if (!at.empty() && fs::exists(fs::symlink_status(at, ec)) && !fs::is_directory(at, ec)) {
    if (at == dir.lexically_normal() || missing.empty()) fail("{} {}: {} is not a folder", option, target, at.string());
    fail("{} {}: cannot make folder {}: {} is not a folder", option, target, dir.string(), at.string());
  }
  std::vector<std::string> made;
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    if (::mkdir(it->c_str(), 0777) != 0 && errno != EEXIST) {
      const int e = errno;
      for (auto d = made.rbegin(); d != made.rend(); ++d) rmdir(d->c_str());  // innermost first
      fail("{} {}: cannot make folder {}: {}", option, target, dir.string(), std::strerror(e));
    }
    if (!fs::is_directory(*it, ec)) fail("{} {}: cannot make folder {}: {} is not a folder", option, target, dir.string(), *it);
    made.push_back(*it);
  }
  std::reverse(made.begin(), made.end());
  return made;
}

namespace {

// Copies the file `from` into the device or FIFO `to`, as it is (no truncation, no rename).
void copyInto(const std::string& from, const std::string& to, const std::string& option, const std::string& target) {
  const int in = open(from.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) fail("{} {}: cannot read back {}: {}", option, target, from, std::strerror(errno));
  const int out = open(to.c_str(), O_WRONLY | O_CLOEXEC);
  if (out < 0) {
    const int e = errno;
    close(in);
    fail("{} {}: cannot be written: {}", option, target, std::strerror(e));
  }
  std::vector<char> buf(1 << 20);
  int error = 0;
  for (;;) {
    const ssize_t n = read(in, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n < 0) error = errno;
      break;
    }
    for (ssize_t done = 0; done < n && !error;) {
      const ssize_t w = write(out, buf.data() + done, size_t(n - done));
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) error = w < 0 ? errno : ENOSPC;
      else done += w;
    }
    if (error) break;
  }
  close(in);
  if (close(out) != 0 && !error) error = errno;
  if (error) fail("{} {}: write failed: {}", option, target, std::strerror(error));
}

}  // namespace

void AtomicOutput::commit() {
  POSETALK_CHECK(!committed_);
  if (device_) {
    if (scratch_) {
      copyInto(scratch_->path(), final_, option_, target_);
      scratch_.reset();
    }
    committed_ = true;
    return;
  }
  if (std::rename(temp_.c_str(), final_.c_str()) != 0) {
    fail("{} {}: cannot rename the finished file into place: {}", option_, target_, std::strerror(errno));
  }
  committed_ = true;
  unregisterTemp(slot_);
  slot_ = -1;
}

namespace {

void writeTemp(const AtomicOutput& out, const std::string& bytes) {
  FILE* f = std::fopen(out.temp().c_str(), "wb");
  if (!f) fail("{}: cannot be written: {}", out.target(), std::strerror(errno));
  const size_t wrote = std::fwrite(bytes.data(), 1, bytes.size(), f);
  int error = wrote == bytes.size() ? 0 : errno;
  if (std::fflush(f) != 0 && !error) error = errno;
  if (std::fclose(f) != 0 && !error) error = errno;
  if (error) fail("{}: write failed: {}", out.target(), std::strerror(error));
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& bytes) {
  AtomicOutput out(path, "-o", OutputAccess::Sequential);
  writeTemp(out, bytes);
  out.commit();
}

void replaceFilesTogether(const std::vector<std::pair<std::string, std::string>>& files,
                          const std::vector<std::string>& stale) {
  std::vector<std::unique_ptr<AtomicOutput>> outs;
  try {
    for (const auto& [path, bytes] : files) {
      outs.push_back(std::make_unique<AtomicOutput>(path, "-o", OutputAccess::Sequential));
      writeTemp(*outs.back(), bytes);
    }
    for (const std::string& path : stale) {
      if (unlink(path.c_str()) != 0 && errno != ENOENT) {
        fail("{}: cannot remove this file of an earlier run: {}", path, std::strerror(errno));
      }
    }
    for (auto& out : outs) out->commit();
  } catch (...) {
    while (!outs.empty()) outs.pop_back();  // the last first: a folder the first made is empty by then
    throw;
  }
}

void installCleanupSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = removeTempsAndExit;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    // A signal the parent chose to ignore (nohup, a shell's background job)
    // stays ignored.
    struct sigaction old {};
    sigaction(sig, nullptr, &old);
    if (old.sa_handler != SIG_IGN) sigaction(sig, &sa, nullptr);
  }
}

TemporaryFile::TemporaryFile(const std::string& prefix, const std::string& suffix) {
  const char* env = std::getenv("TMPDIR");
  const std::string dir = env && *env ? env : "/tmp";
  // mkstemps() would create the file before it could be registered for the
  // signal handler; the name is made here instead, as mkstemps makes it.
  static constexpr char kLetters[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  static std::atomic<uint64_t> counter{0};
  std::random_device entropy;
  for (int attempt = 0; attempt < 100; ++attempt) {
    uint64_t bits = (uint64_t(entropy()) << 32 | entropy()) ^ (uint64_t(getpid()) << 20) ^ counter++;
    std::string name(6, 'X');
    for (char& c : name) {
      c = kLetters[bits % 62];
      bits /= 62;
    }
    const std::string path = dir + "/" + prefix + "-" + name + suffix;
    if (createRegistered(path, slot_)) {
      path_ = path;
      return;
    }
    if (errno != EEXIST) break;
  }
  fail("cannot create a temporary file in {} (the folder $TMPDIR names, else /tmp): {}", dir, std::strerror(errno));
}

TemporaryFile::~TemporaryFile() {
  unlink(path_.c_str());
  unregisterTemp(slot_);
}

}  // namespace posetalk
