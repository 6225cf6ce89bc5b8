// An output file that appears at its path only when complete.
//
// Everything is written to a temporary file beside the target (same folder, so
// the final rename is atomic on POSIX file systems); commit() renames it into
// place. If the writer throws, is destroyed uncommitted, or the process gets
// SIGINT/SIGTERM/SIGHUP, the temporary file is removed. A SIGKILL leaves only a
// hidden ".<name>.*.tmp" file, never a half-written file at the target path.
#pragma once

#include <string>

namespace posetalk {

class AtomicOutput {
 public:
  // Checks that the target is not a folder and that its folder exists and is
  // writable (by creating the temporary file); throws Error naming `option`
  // (e.g. "-o") and the path otherwise.
  AtomicOutput(const std::string& target, const std::string& option = "-o");
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::string& target() const { return target_; }
  const std::string& temp() const { return temp_; }
  void commit();

 private:
  std::string target_;
  std::string temp_;
  int slot_ = -1;  // index in the signal-cleanup registry
  bool committed_ = false;
};

// Writes `bytes` to `path` through an AtomicOutput; throws Error naming the
// path if the folder is unwritable or the disk fills.
void writeFileAtomically(const std::string& path, const std::string& bytes);

// Installs SIGINT/SIGTERM/SIGHUP handlers that remove every uncommitted
// temporary file and then exit with 128+signal. Called once from main().
void installCleanupSignalHandlers();

}  // namespace posetalk
