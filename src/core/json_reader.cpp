#include "src/core/json_reader.h"

#include <filesystem>
#include <fstream>

#include "src/core/input_file.h"

namespace posetalk {

json parseJsonFile(const std::string& path) {
  requireRegularFile(path);
  std::ifstream f(path);
  try {
    return json::parse(f);
  } catch (const json::parse_error& e) {
    fail("{}: not valid JSON ({})", path, e.what());
  }
}

}  // namespace posetalk
