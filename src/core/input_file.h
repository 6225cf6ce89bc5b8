// One rule for inputs: a file posetalk reads whole (a model, a scene, a CSV,
// an NPY, an image, an OBJ) must be a regular file. /dev/zero, a FIFO or a
// folder would make a reader spin forever or grow without bound; each is one
// line naming the path instead. (Audio is the exception: FFmpeg may read it
// from a FIFO, and the audio decoder checks for itself.)
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>

namespace posetalk {

// What a non-regular file is, for messages: "a folder", "a character
// device", "a block device", "a FIFO", "a socket" (else "not a regular file").
const char* fileKind(mode_t mode);

// Throws Error unless `path` (symbolic links followed) is a regular file:
//   "<path>: no such <what>"
//   "<path>: is a folder, expected <a what>"
//   "<path>: is a character device (not a regular file), expected <a what>"
//   "<path>: cannot be read: <why>"
// `what` names what the file should be ("file", "pose CSV", ".npy file");
// `subject`, if given, comes first: an option as "--style <path>: ...",
// anything else as "scene.json: background: <path>: ...".
// Returns the file's size in bytes, the most any reader may take from it.
uint64_t requireRegularFile(const std::string& path, const std::string& what = "file",
                            const std::string& subject = "");

// The bytes of a regular file (requireRegularFile first), read up to the size
// it had when checked.
std::string readRegularFile(const std::string& path, const std::string& what = "file");

}  // namespace posetalk
