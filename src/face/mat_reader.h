// MATLAB .mat files through libmatio (v5 and v7.3), for the files
// Deep3DFaceRecon writes: BFM_model_front.mat and per-frame coefficients.
#pragma once

#include <string>
#include <vector>

namespace posetalk {

// A numeric matrix as doubles, column-major, with its two dimensions.
struct MatMatrix {
  size_t rows = 0, cols = 0;
  std::vector<double> data;
  double at(size_t r, size_t c) const { return data[c * rows + r]; }
  bool empty() const { return data.empty(); }
};

class MatReader {
 public:
  // Throws Error naming the file if it is missing or not a .mat file.
  explicit MatReader(const std::string& path);
  ~MatReader();
  MatReader(const MatReader&) = delete;
  MatReader& operator=(const MatReader&) = delete;

  // A real 2-D numeric variable. Absent: an Error saying `expected` (what the
  // file was supposed to be) if `required`, else an empty matrix.
  MatMatrix matrix(const char* name, bool required, const char* expected) const;
  // A vector stored as [1, n] or [n, 1].
  std::vector<double> vector(const char* name, const char* expected) const;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  void* mat_ = nullptr;  // mat_t*
};

}  // namespace posetalk
