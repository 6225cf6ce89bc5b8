// Reading JSON files people write by hand (scenes, speaker styles, dataset
// manifests): every error names the file and the dotted key path, and a key
// nobody reads is reported as a likely typo. Keys starting with "//" are
// comments.
#pragma once

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <cmath>
#include <exception>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "src/core/error.h"

namespace posetalk {

using nlohmann::json;

// Parses a JSON file; a missing file or a syntax error is one clear line.
json parseJsonFile(const std::string& path);
// Parses JSON text; a syntax error (or a number too large for a double) is
// an Error "<where>: not valid JSON (<what and where in the text>)".
json parseJsonText(const std::string& text, const std::string& where);
// nlohmann's message without its "[json.exception.parse_error.101] " prefix,
// elided to a readable length.
std::string jsonProblem(const json::exception& e);
// A value for an error message: its JSON, elided past `limit` characters
// (a model file's arrays run to thousands).
std::string shortJson(const json& v, size_t limit = 60);

// Walks a JSON object recording the dotted path, so errors say which key.
class JsonReader {
 public:
  JsonReader(const std::string& file, const json& j, std::string prefix = "")
      : file_(file), j_(j), prefix_(std::move(prefix)) {
    if (!j_.is_object()) fail("{}: {}: expected an object", file_, prefix_.empty() ? "(top level)" : prefix_);
  }
  ~JsonReader() noexcept(false) {
    if (std::uncaught_exceptions() > 0) return;
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (it.key().rfind("//", 0) == 0) continue;  // comments
      if (!used_.count(it.key())) fail("{}: unknown key {} (a typo?)", file_, key(it.key()));
    }
  }
  bool has(const std::string& k) const { return j_.contains(k); }
  JsonReader object(const std::string& k) {
    used_.insert(k);
    return JsonReader(file_, at(k), key(k));
  }
  const json& raw(const std::string& k) {
    used_.insert(k);
    return at(k);
  }
  double number(const std::string& k, double lo, double hi) {
    used_.insert(k);
    const json& v = at(k);
    if (!v.is_number() || v.get<double>() < lo || v.get<double>() > hi) {
      fail("{}: {}: expected a number from {} to {}, got {}", file_, key(k), lo, hi, shortJson(v));
    }
    return v.get<double>();
  }
  int integer(const std::string& k, int lo, int hi) {
    used_.insert(k);
    const json& v = at(k);
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi) {
      fail("{}: {}: expected an integer from {} to {}, got {}", file_, key(k), lo, hi, shortJson(v));
    }
    return v.get<int>();
  }
  bool boolean(const std::string& k) {
    used_.insert(k);
    const json& v = at(k);
    if (!v.is_boolean()) fail("{}: {}: expected true or false, got {}", file_, key(k), shortJson(v));
    return v.get<bool>();
  }
  std::string string(const std::string& k) {
    used_.insert(k);
    const json& v = at(k);
    if (!v.is_string()) fail("{}: {}: expected a string, got {}", file_, key(k), shortJson(v));
    return v.get<std::string>();
  }
  std::vector<float> numbers(const std::string& k, size_t count) {
    used_.insert(k);
    const json& v = at(k);
    bool ok = v.is_array() && v.size() == count;
    // Finite as floats too: 1e39 is a double but inf as a float.
    for (size_t i = 0; ok && i < count; ++i) ok = v[i].is_number() && std::abs(v[i].get<double>()) <= 3.4e38;
    if (!ok) fail("{}: {}: expected an array of {} numbers, got {}", file_, key(k), count, shortJson(v));
    std::vector<float> out;
    for (const auto& x : v) out.push_back(x.get<float>());
    return out;
  }
  // Optional keys: the default when absent, checked like the above when present.
  double numberOr(const std::string& k, double lo, double hi, double fallback) {
    return has(k) ? number(k, lo, hi) : fallback;
  }
  int integerOr(const std::string& k, int lo, int hi, int fallback) { return has(k) ? integer(k, lo, hi) : fallback; }
  std::string stringOr(const std::string& k, const std::string& fallback) { return has(k) ? string(k) : fallback; }
  Eigen::Vector3f vec3(const std::string& k) {
    auto v = numbers(k, 3);
    return {v[0], v[1], v[2]};
  }
  std::string key(const std::string& k) const { return prefix_.empty() ? k : prefix_ + "." + k; }
  const std::string& file() const { return file_; }

 private:
  // A required key; its absence names the file and the key.
  const json& at(const std::string& k) const {
    const auto it = j_.find(k);
    if (it == j_.end()) fail("{}: {}: missing (a required key)", file_, key(k));
    return *it;
  }
  std::string file_;
  const json& j_;
  std::string prefix_;
  std::set<std::string> used_;
};


}  // namespace posetalk
