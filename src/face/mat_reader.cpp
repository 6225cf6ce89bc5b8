#include "src/face/mat_reader.h"

#include <matio.h>

#include <filesystem>

#include "src/core/error.h"
#include "src/core/input_file.h"

namespace posetalk {

MatReader::MatReader(const std::string& path) : path_(path) {
  requireRegularFile(path);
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
