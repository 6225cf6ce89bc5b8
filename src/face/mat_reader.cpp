#include "src/face/mat_reader.h"

#include <matio.h>
#include <zlib.h>

#include <fmt/format.h>

#include <fstream>

#include <algorithm>
#include <filesystem>
#include <limits>

#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {
namespace {

// libmatio allocates whatever a MAT5 file's tags claim (a name, the
// dimensions, the data) before it reads them, so a damaged file claiming
// gigabytes runs the process out of memory. This walks the file's tags
// first and refuses any that claims more than what holds it: a top-level
// element more than the rest of the file, a part of a matrix more than the
// matrix, a matrix more values than its data has bytes. A compressed
// element's start is inflated (a few kB) to check its matrix header the
// same way; its contents cannot claim more than deflate's ~1000:1.
class Mat5Check {
 public:
  Mat5Check(const std::string& path, std::ifstream& in, uint64_t size) : path_(path), in_(in), size_(size) {}

  void run() {
    // Only v5 and v7.3 files (both start with a 128-byte text header): for
    // anything else libmatio tries MATLAB v4, whose headerless layout any
    // bytes fit, and allocates the name length the first bytes happen to say.
    unsigned char header[128] = {};
    const bool little = read(0, header, sizeof header) && header[126] == 'I' && header[127] == 'M';
    const bool big = header[126] == 'M' && header[127] == 'I';
    if (!little && !big) fail("{}: not a MATLAB v5 or v7.3 .mat file", path_);
    swap_ = big;
    // The version: 0x0100 for v5 (and v7), 0x0200 for v7.3 (HDF5, read by
    // libhdf5). Any other went unchecked to libmatio, which allocated what
    // its tags claimed (2 GB for a 142-byte file of version 0x01ff).
    const uint16_t version = u16(header + 124);
    if (version == 0x0200) return;
    if (version != 0x0100) fail("{}: not a MATLAB v5 or v7.3 .mat file (version 0x{:04x})", path_, version);
    uint64_t at = 128;
    while (at + 8 <= size_) {
      unsigned char tag[8];
      if (!read(at, tag, 8)) return;
      const uint32_t type = u32(tag), bytes = u32(tag + 4);
      if (type >> 16) {  // a small element: 4 bytes of data inline
        at += 8;
        continue;
      }
      if (bytes > size_ - at - 8) refuse("an element claims {} bytes, {} are left", bytes, size_ - at - 8);
      if (type == kMatrix) {
        std::vector<unsigned char> start(std::min<uint64_t>(bytes, kHeaderBytes));
        read(at + 8, start.data(), start.size());
        matrix(start, bytes);
      } else if (type == kCompressed) {
        compressed(at + 8, bytes);
      }
      at += 8 + uint64_t(bytes);
      if (type != kCompressed) at = (at + 7) / 8 * 8;  // compressed data is not padded (libmatio reads on from its end)
    }
  }

 private:
  static constexpr uint32_t kInt32 = 5, kUInt32 = 6, kMatrix = 14, kCompressed = 15;  // MAT5 data types
  static constexpr uint32_t kSparse = 5;                                  // the mxSPARSE class
  static constexpr size_t kHeaderBytes = 4096;  // a matrix's flags, dimensions and name fit in this

  template <class... Args>
  [[noreturn]] void refuse(fmt::format_string<Args...> f, Args&&... args) const {
    fail("{}: a damaged .mat file ({})", path_, fmt::format(f, std::forward<Args>(args)...));
  }
  bool read(uint64_t at, unsigned char* out, size_t n) {
    in_.clear();
    in_.seekg(std::streamoff(at));
    in_.read(reinterpret_cast<char*>(out), std::streamsize(n));
    return size_t(in_.gcount()) == n;
  }
  uint16_t u16(const unsigned char* p) const { return swap_ ? uint16_t(p[0] << 8 | p[1]) : uint16_t(p[1] << 8 | p[0]); }
  uint32_t u32(const unsigned char* p) const {
    return swap_ ? uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]
                 : uint32_t(p[3]) << 24 | uint32_t(p[2]) << 16 | uint32_t(p[1]) << 8 | p[0];
  }

  // A matrix element's body (`head` is its first bytes, `bytes` its whole
  // length as claimed): flags, dimensions, name, then the data, each a tag
  // that must fit in what is left of the matrix.
  void matrix(const std::vector<unsigned char>& head, uint64_t bytes) {
    uint64_t at = 0, values = 1;
    uint32_t arrayClass = 0;
    static const char* const kParts[] = {"array flags", "dimensions", "name", "data"};
    for (int part = 0; part < 4; ++part) {  // flags, dimensions, name, data
      // libmatio reads the flags, dimensions and name tags wherever they
      // are, past the matrix's end too, and allocates what they claim.
      if (at + 8 > bytes) {
        if (part < 3) refuse("its {} tag runs past the matrix's {} bytes", kParts[part], bytes);
        break;
      }
      if (at + 8 > head.size()) break;
      uint32_t type = u32(&head[at]), n = u32(&head[at + 4]);
      uint64_t span = 8;
      if (type >> 16) {
        n = type >> 16, type &= 0xffff, span = 8;
      } else {
        span = 8 + (uint64_t(n) + 7) / 8 * 8;
      }
      if (n > bytes - std::min(bytes, at + 8)) refuse("a matrix part claims {} bytes of the matrix's {}", n, bytes);
      // Array flags: two uint32s, as the format says and every writer does.
      // libmatio reads 16 bytes for them whatever the tag claims, so with a
      // longer claim it would read its dimensions from inside the flags.
      if (part == 0 && (type != kUInt32 || n != 8)) refuse("its array flags are not two uint32s");
      if (part == 0 && at + 12 <= head.size()) arrayClass = u32(&head[at + 8]) & 0xff;
      // Deep3DFaceRecon's files hold dense matrices only; libmatio sizes a
      // sparse one's buffers from dimensions nothing bounds.
      if (part == 0 && arrayClass == kSparse) refuse("a sparse matrix, which posetalk does not read");
      // Dimensions: at least two int32s. libmatio reads other types as if
      // they were (and allocates what that says), so they are refused here.
      if (part == 1 && (type != kInt32 || n % 4 != 0 || n < 8)) refuse("its dimensions are not two or more int32s");
      // At most 32 dimensions (MATLAB's own limit is higher, Deep3DFaceRecon
      // writes 2): the name's tag then lies within the kHeaderBytes checked.
      if (part == 1 && n > 4 * 32) refuse("{} dimensions", n / 4);
      if (part == 1) {
        for (uint64_t k = 0; k < n / 4 && at + 8 + 4 * k + 4 <= head.size(); ++k) {
          const uint64_t d = u32(&head[at + 8 + 4 * k]);
          if (d != 0 && values > (uint64_t(1) << 40) / d) refuse("the dimensions multiply past 2^40");
          values *= d;
        }
        // Each value (or cell, or field) takes at least a byte of the matrix.
        if (values > bytes) refuse("{} values in a matrix of {} bytes", values, bytes);
      }
      at += span;
    }
  }

  void compressed(uint64_t at, uint32_t bytes) {
    std::vector<unsigned char> packed(std::min<uint64_t>(bytes, 64 * 1024));
    read(at, packed.data(), packed.size());
    std::vector<unsigned char> head(8 + kHeaderBytes);
    z_stream z{};
    if (inflateInit(&z) != Z_OK) return;
    z.next_in = packed.data();
    z.avail_in = uInt(packed.size());
    z.next_out = head.data();
    z.avail_out = uInt(head.size());
    inflate(&z, Z_SYNC_FLUSH);
    head.resize(head.size() - z.avail_out);
    inflateEnd(&z);
    if (head.size() < 8) return;  // libmatio finds out
    const uint32_t type = u32(head.data()), inner = u32(head.data() + 4);
    const uint64_t limit = uint64_t(bytes) * 1100 + 4096;
    if (inner > limit) refuse("a compressed element of {} bytes claims {} inflated", bytes, inner);
    if (type == kMatrix) matrix(std::vector<unsigned char>(head.begin() + 8, head.end()), inner);
  }

  const std::string& path_;
  std::ifstream& in_;
  uint64_t size_;
  bool swap_ = false;
};

}  // namespace

MatReader::MatReader(const std::string& path) : path_(path) {
  requireRegularFile(path);
  {
    std::ifstream in(path, std::ios::binary);
    std::error_code ec;
    const uint64_t size = std::filesystem::file_size(path, ec);
    if (in && !ec) Mat5Check(path, in, size).run();
  }
  mat_ = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (!mat_) fail("{}: not a MATLAB .mat file libmatio can read", path);
}

MatReader::~MatReader() {
  if (mat_) Mat_Close(static_cast<mat_t*>(mat_));
}

MatMatrix MatReader::matrix(const char* name, bool required, const char* expected) const {
  struct Var {
    matvar_t* v;
    ~Var() {
      if (v) Mat_VarFree(v);
    }
  } var{Mat_VarRead(static_cast<mat_t*>(mat_), name)};
  MatMatrix m;
  if (!var.v) {
    if (required) fail("{}: has no variable {} (not {}?)", path_, name, expected);
    return m;
  }
  if (var.v->rank != 2 || var.v->isComplex || !var.v->data) fail("{}: {} is not a real 2-D matrix", path_, name);
  m.rows = var.v->dims[0];
  m.cols = var.v->dims[1];
  const size_t n = m.rows * m.cols;
  // libmatio can return dimensions its data does not hold (a damaged file):
  // read only what it holds.
  if ((m.cols != 0 && n / m.cols != m.rows) || var.v->data_size <= 0 ||
      n > var.v->nbytes / size_t(var.v->data_size)) {
    fail("{}: {} claims {}x{} values but holds {} bytes (a damaged file?)", path_, name, m.rows, m.cols, var.v->nbytes);
  }
  m.data.resize(n);
  auto copy = [&](auto* p) {
    for (size_t i = 0; i < n; ++i) m.data[i] = double(p[i]);
  };
  switch (var.v->class_type) {
    case MAT_C_DOUBLE: copy(static_cast<const double*>(var.v->data)); break;
    case MAT_C_SINGLE: copy(static_cast<const float*>(var.v->data)); break;
    case MAT_C_INT32: copy(static_cast<const int32_t*>(var.v->data)); break;
    case MAT_C_UINT32: copy(static_cast<const uint32_t*>(var.v->data)); break;
    case MAT_C_INT64: copy(static_cast<const int64_t*>(var.v->data)); break;
    case MAT_C_UINT64: copy(static_cast<const uint64_t*>(var.v->data)); break;
    case MAT_C_INT16: copy(static_cast<const int16_t*>(var.v->data)); break;
    case MAT_C_UINT16: copy(static_cast<const uint16_t*>(var.v->data)); break;
    case MAT_C_UINT8: copy(static_cast<const uint8_t*>(var.v->data)); break;
    case MAT_C_INT8: copy(static_cast<const int8_t*>(var.v->data)); break;
    default: fail("{}: {} is not numeric", path_, name);
  }
  return m;
}

std::vector<double> MatReader::vector(const char* name, const char* expected) const {
  MatMatrix m = matrix(name, true, expected);
  if (m.rows != 1 && m.cols != 1) fail("{}: {} is {}x{}, expected a vector", path_, name, m.rows, m.cols);
  return m.data;
}

}  // namespace posetalk
