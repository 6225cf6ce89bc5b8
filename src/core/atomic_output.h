// An output file that appears at its path only when complete.
//
// Missing parent folders of the target are made first (as Blender and
// ffmpeg-based tools do for frame patterns); a parent that cannot be made (a
// file in the way, no permission) is an Error naming the path. Everything is
// written to a temporary file beside the target (same folder, so the final
// rename is atomic on POSIX file systems); commit() renames it into place. If the writer throws, is destroyed uncommitted, or the process gets
// SIGINT/SIGTERM/SIGHUP, the temporary file is removed. A SIGKILL leaves only a
// hidden ".<name>.*.tmp" file, never a half-written file at the target path.
//
// What the target is decides how it is written:
// - a new path or a regular file: temporary file + rename, as above;
// - a symbolic link: followed (to any depth); the file it points to gets the
//   temporary + rename treatment in its own folder, so the link survives and
//   points at the new file;
// - an existing character device or FIFO (-o /dev/null to time a run, a pipe
//   to another program): written in place, never renamed over or removed, so
//   /dev/null stays a device. A writer that only writes its bytes front to
//   back (OutputAccess::Sequential) writes straight into it; one that seeks
//   back or reads its own file again (MP4 with +faststart, OpenEXR, cairo's
//   SVG) writes a scratch file in $TMPDIR whose bytes commit() copies into
//   the device (OutputAccess::Seekable, the default);
// - anything else (a folder, a socket, a block device) is refused, naming the
//   option and the path.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace posetalk {

// A scratch file in $TMPDIR (else /tmp) named PREFIX-XXXXXX + SUFFIX,
// removed when this goes or when the process gets SIGINT/SIGTERM/SIGHUP, as
// AtomicOutput's temporary files are; an Error naming the folder if it
// cannot be made.
class TemporaryFile {
 public:
  TemporaryFile(const std::string& prefix, const std::string& suffix);
  ~TemporaryFile();
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int slot_ = -1;  // index in the signal-cleanup registry
};

// How the writer uses the file temp() names. Sequential: opened once and
// written front to back (a device target is then written directly).
// Seekable: the writer may seek, rewrite or read back what it wrote.
enum class OutputAccess { Sequential, Seekable };

class AtomicOutput {
 public:
  // Checks what the target is (see above), makes its folder if missing, and
  // checks that it is writable (by creating the temporary file); throws Error
  // naming `option` (e.g. "-o") and the path otherwise. Folders it made are
  // removed again (when still empty) if the output is never committed.
  AtomicOutput(const std::string& target, const std::string& option = "-o",
               OutputAccess how = OutputAccess::Seekable);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  // The path as the user gave it (for messages).
  const std::string& target() const { return target_; }
  // Where the writer writes: a temporary file, or the device itself.
  const std::string& temp() const { return temp_; }
  // True when the target is a character device or a FIFO.
  bool toDevice() const { return device_; }
  // Renames the temporary file into place (or copies the scratch file into
  // the device); throws Error naming the option and path if that fails.
  void commit();

 private:
  std::string target_;
  std::string option_;
  std::string final_;  // the file the target names, symbolic links followed
  std::string temp_;
  std::unique_ptr<TemporaryFile> scratch_;  // a Seekable writer's file for a device
  std::vector<std::string> madeFolders_;  // innermost first
  int slot_ = -1;  // index in the signal-cleanup registry
  bool device_ = false;
  bool committed_ = false;
};

// Makes `folder` and its missing parents (nothing if it exists). Throws Error
// "<option> <target>: cannot make folder <folder>: <why>" (e.g. a parent is a
// regular file); `target` is the output the folder is for (may be `folder`
// itself). Returns the folders it made, innermost first.
std::vector<std::string> makeFolders(const std::string& folder, const std::string& option,
                                     const std::string& target);
inline std::vector<std::string> makeFolders(const std::string& folder, const std::string& option) {
  return makeFolders(folder, option, folder);
}

// Writes `bytes` to `path` through an AtomicOutput; throws Error naming the
// path if the folder is unwritable or the disk fills ("No space left on device").
void writeFileAtomically(const std::string& path, const std::string& bytes);

// Replaces a set of files as one: every file of `files` (path, bytes) is
// written completely under a temporary name first; only then are the paths
// of `stale` removed (outputs of an earlier run that this one does not make)
// and the new files renamed into place. A failure before that leaves every
// old file untouched.
void replaceFilesTogether(const std::vector<std::pair<std::string, std::string>>& files,
                          const std::vector<std::string>& stale);

// Installs SIGINT/SIGTERM/SIGHUP handlers that remove every uncommitted
// temporary file and then exit with 128+signal. Called once from main().
void installCleanupSignalHandlers();

}  // namespace posetalk
