#include "src/core/atomic_output.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "src/core/error.h"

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

extern "C" void removeTempsAndExit(int sig) {
  for (int i = 0; i < kSlots; ++i) {
    if (g_used[i].load()) unlink(g_paths[i]);
  }
  _exit(128 + sig);
}

}  // namespace

AtomicOutput::AtomicOutput(const std::string& target, const std::string& option)
    : target_(target) {
  namespace fs = std::filesystem;
  if (target.empty()) fail("{}: the output path is empty", option);
  std::error_code ec;
  if (fs::is_directory(target, ec)) fail("{} {}: is a folder, expected a file name", option, target);
  fs::path p(target);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  madeFolders_ = makeFolders(dir.string(), option, target);

  static std::atomic<unsigned> counter{0};
  std::string name = p.filename().string();
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string candidate = (dir / fmt::format(".{}.{}-{}.tmp", name, getpid(), counter++)).string();
    int fd = open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0) {
      close(fd);
      temp_ = candidate;
      slot_ = registerTemp(temp_);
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

void AtomicOutput::commit() {
  POSETALK_CHECK(!committed_);
  if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
    fail("-o {}: cannot rename the finished file into place: {}", target_, std::strerror(errno));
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
  const bool ok = (std::fclose(f) == 0) && wrote == bytes.size();
  if (!ok) fail("{}: write failed (disk full?)", out.target());
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& bytes) {
  AtomicOutput out(path);
  writeTemp(out, bytes);
  out.commit();
}

void replaceFilesTogether(const std::vector<std::pair<std::string, std::string>>& files,
                          const std::vector<std::string>& stale) {
  std::vector<std::unique_ptr<AtomicOutput>> outs;
  try {
    for (const auto& [path, bytes] : files) {
      outs.push_back(std::make_unique<AtomicOutput>(path));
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
  std::string path = dir + "/" + prefix + "-XXXXXX" + suffix;
  const int fd = mkstemps(path.data(), int(suffix.size()));
  if (fd < 0) fail("cannot create a temporary file in {} (the folder $TMPDIR names, else /tmp): {}", dir, std::strerror(errno));
  close(fd);
  path_ = path;
  slot_ = registerTemp(path_);
}

TemporaryFile::~TemporaryFile() {
  unlink(path_.c_str());
  unregisterTemp(slot_);
}

}  // namespace posetalk
