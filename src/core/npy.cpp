#include "src/core/npy.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <regex>

#include "src/core/atomic_output.h"
#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {

std::string npyBytes(const float* data, const std::vector<size_t>& shape) {
  std::string dims;
  size_t count = 1;
  for (size_t d : shape) {
    dims += std::to_string(d) + ",";
    count *= d;
  }
  if (shape.size() > 1) dims.pop_back();  // (T, D); a 1-D shape keeps its comma: (T,)
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Magic (6) + version (2) + length (2) + header + '\n' is padded to 64 bytes.
  const size_t total = (10 + header.size() + 1 + 63) / 64 * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header += '\n';
  std::string b("\x93NUMPY\x01\x00", 8);
  const auto len = uint16_t(header.size());
  b.append(reinterpret_cast<const char*>(&len), 2);
  b += header;
  b.append(reinterpret_cast<const char*>(data), count * sizeof(float));
  return b;
}

void writeNpy(const std::string& path, const float* data, const std::vector<size_t>& shape) {
  writeFileAtomically(path, npyBytes(data, shape));
}

namespace {

// numpy.load refuses headers longer than this by default (max_header_size).
constexpr size_t kMaxHeader = 10000;

// The text of the header's shape tuple, e.g. "2, 70" of 'shape': (2, 70).
bool shapeText(const std::string& header, std::string& dims) {
  size_t at = header.find("'shape'");
  if (at == std::string::npos) return false;
  at += 7;
  auto skipSpace = [&] {
    while (at < header.size() && std::isspace(static_cast<unsigned char>(header[at]))) ++at;
  };
  skipSpace();
  if (at >= header.size() || header[at] != ':') return false;
  ++at;
  skipSpace();
  if (at >= header.size() || header[at] != '(') return false;
  const size_t close = header.find(')', at);
  if (close == std::string::npos) return false;
  dims = header.substr(at + 1, close - at - 1);
  return true;
}

}  // namespace

NpyArray readNpy(const std::string& path) {
  const std::string b = readRegularFile(path, ".npy file");
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0) fail("{}: not a NumPy .npy file", path);
  const int major = uint8_t(b[6]);
  size_t headerLen = 0, offset = 0;
  if (major == 1) {
    headerLen = uint8_t(b[8]) | (size_t(uint8_t(b[9])) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) fail("{}: truncated .npy header", path);
    uint32_t l;
    std::memcpy(&l, b.data() + 8, 4);
    headerLen = l;
    offset = 12;
  } else {
    fail("{}: .npy format version {} is not supported", path, major);
  }
  if (headerLen > kMaxHeader) fail("{}: its .npy header is {} bytes long, expected at most {}", path, headerLen, kMaxHeader);
  if (offset + headerLen > b.size()) fail("{}: truncated .npy header", path);
  const std::string header = b.substr(offset, headerLen);
  std::smatch m;
  if (!std::regex_search(header, m, std::regex(R"('descr'\s*:\s*'([<>|=]?)([fi])(\d)')"))) {
    fail("{}: .npy dtype is not float or int", path);
  }
  const std::string order = m[1], kind = m[2];
  const int bytes = m[3].str()[0] - '0';
  if (order == ">") fail("{}: big-endian .npy arrays are not supported", path);
  if (!((kind == "f" && (bytes == 4 || bytes == 8)) || (kind == "i" && (bytes == 4 || bytes == 8)))) {
    fail("{}: .npy dtype {}{} is not supported (float32/64, int32/64)", path, kind, bytes);
  }
  if (std::regex_search(header, std::regex(R"('fortran_order'\s*:\s*True)"))) {
    fail("{}: Fortran-ordered .npy arrays are not supported (save with np.ascontiguousarray)", path);
  }
  std::string dims;
  if (!shapeText(header, dims)) fail("{}: .npy header has no shape", path);
  // The shape's numbers, parsed here with overflow checks: nothing is
  // allocated until the file is known to hold every value it promises.
  const size_t dataStart = offset + headerLen;
  const uint64_t holds = (b.size() - dataStart) / size_t(bytes);
  auto trim = [](const std::string& t) {
    size_t from = 0, to = t.size();
    while (from < to && std::isspace(static_cast<unsigned char>(t[from]))) ++from;
    while (to > from && std::isspace(static_cast<unsigned char>(t[to - 1]))) --to;
    return t.substr(from, to - from);
  };
  std::string shown = trim(dims);  // for messages
  if (shown.size() > 60) shown = shown.substr(0, 57) + "...";
  std::vector<std::string> tokens;
  for (size_t at = 0;;) {
    const size_t comma = dims.find(',', at);
    tokens.push_back(trim(dims.substr(at, comma == std::string::npos ? std::string::npos : comma - at)));
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  if (tokens.size() == 1 && tokens[0].empty()) tokens.clear();             // (): a scalar
  else if (tokens.size() > 1 && tokens.back().empty()) tokens.pop_back();  // (5,): one dimension
  if (tokens.size() > 32) fail("{}: its header's shape ({}) has more than 32 dimensions", path, shown);
  NpyArray a;
  uint64_t count = 1;
  bool tooBig = false, overflow = false, empty = false;  // a number past 2^64; the product; a zero
  for (const std::string& t : tokens) {
    if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos) {
      fail("{}: its header's shape ({}) is not a list of whole numbers", path, shown);
    }
    uint64_t d = 0;
    for (char c : t) {
      if (d > (UINT64_MAX - uint64_t(c - '0')) / 10) tooBig = true;
      d = d * 10 + uint64_t(c - '0');
    }
    empty = empty || d == 0;
    if (d != 0 && count > UINT64_MAX / d) overflow = true;
    count *= d;
    a.shape.push_back(size_t(d));
  }
  overflow = tooBig || (overflow && !empty);
  if (overflow) {
    fail("{}: its header promises more than {} values (shape ({})) but the file holds {}", path, UINT64_MAX, shown, holds);
  }
  if (count > holds) fail("{}: its header promises {} values but the file holds {}", path, count, holds);
  if (empty) fail("{}: its header's shape ({}) holds no values", path, shown);
  a.data.resize(size_t(count));
  const char* p = b.data() + dataStart;
  for (size_t i = 0; i < count; ++i, p += bytes) {
    if (kind == "f" && bytes == 4) { float v; std::memcpy(&v, p, 4); a.data[i] = v; }
    else if (kind == "f") { double v; std::memcpy(&v, p, 8); a.data[i] = float(v); }
    else if (bytes == 4) { int32_t v; std::memcpy(&v, p, 4); a.data[i] = float(v); }
    else { int64_t v; std::memcpy(&v, p, 8); a.data[i] = float(v); }
  }
  return a;
}

}  // namespace posetalk
