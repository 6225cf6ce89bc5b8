#include "src/core/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>

#include "src/core/error.h"

namespace posetalk {
namespace {

std::string withArticle(const std::string& noun) {
  const char c = noun.empty() ? 'x' : char(std::tolower(static_cast<unsigned char>(noun[0])));
  return (std::strchr("aeiou", c) != nullptr ? "an " : "a ") + noun;
}

}  // namespace

const char* fileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

uint64_t requireRegularFile(const std::string& path, const std::string& what, const std::string& subject) {
  // "--style x.json: ...", "scene.json: background: x.png: ..."
  const std::string at = subject.empty() ? path : subject + (subject[0] == '-' ? " " : ": ") + path;
  if (path.empty()) fail("{}: no {} given (the path is empty)", subject.empty() ? "(empty path)" : subject, what);
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) fail("{}: no such {}", at, what);
    fail("{}: cannot be read: {}", at, std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) fail("{}: is a folder, expected {}", at, withArticle(what));
  if (!S_ISREG(st.st_mode)) fail("{}: is {} (not a regular file), expected {}", at, fileKind(st.st_mode), withArticle(what));
  return uint64_t(st.st_size);
}

std::string readRegularFile(const std::string& path, const std::string& what) {
  const uint64_t size = requireRegularFile(path, what);
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail("{}: cannot be read: {}", path, std::strerror(errno));
  std::string bytes(size_t(size), '\0');
  size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = read(fd, bytes.data() + got, bytes.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      close(fd);
      fail("{}: cannot be read: {}", path, std::strerror(e));
    }
    if (n == 0) break;  // it shrank since: what is there
    got += size_t(n);
  }
  close(fd);
  bytes.resize(got);
  return bytes;
}

}  // namespace posetalk
