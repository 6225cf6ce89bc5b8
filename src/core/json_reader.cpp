#include "src/core/json_reader.h"

#include <filesystem>
#include <fstream>

namespace posetalk {

json parseJsonFile(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) fail("{}: no such file", path);
  std::ifstream f(path);
  try {
    return json::parse(f);
  } catch (const json::parse_error& e) {
    fail("{}: not valid JSON ({})", path, e.what());
  }
}

}  // namespace posetalk
