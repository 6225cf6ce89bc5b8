#include "src/core/model_header.h"

#include <filesystem>
#include <fstream>

#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {

std::string modelFileMagic(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char buf[64] = {};
  f.read(buf, sizeof buf);
  const std::string head(buf, size_t(f.gcount()));
  const size_t eol = head.find('\n');
  if (eol == std::string::npos) return "";
  const std::string line = head.substr(0, eol);
  const bool ok = line.rfind("POSETALK-", 0) == 0 && line.size() > 15 && line.compare(line.size() - 6, 6, "-MODEL") == 0;
  return ok ? line : "";
}

ModelHeader readModelHeader(const std::string& path, const char* magic, const char* what) {
  requireRegularFile(path, std::string(what) + " file");
  std::ifstream f(path, std::ios::binary);
  ModelHeader h;
  std::string header;
  if (!std::getline(f, h.magic) || h.magic != magic) fail("{}: not a posetalk {} (no {} header)", path, what, magic);
  if (!std::getline(f, header)) fail("{}: truncated {} (no configuration)", path, what);
  try {
    h.config = json::parse(header);
  } catch (const json::exception&) {
    fail("{}: damaged {} (its configuration is not valid JSON)", path, what);
  }
  if (!h.config.is_object()) fail("{}: damaged {} (its configuration is not a JSON object)", path, what);
  h.weightsOffset = h.magic.size() + 1 + header.size() + 1;
  h.fileBytes = std::filesystem::file_size(path);
  return h;
}

}  // namespace posetalk
