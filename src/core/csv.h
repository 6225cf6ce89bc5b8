// The CSV cell handling the readers share (OpenFace pose files, eval's
// tables): comma-separated cells, spaces around them ignored (OpenFace pads
// its header names), numbers that must be finite.
#pragma once

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

namespace posetalk {

inline std::string trimCsvCell(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : s.substr(a, b - a + 1);
}

inline std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(trimCsvCell(cell));
  return out;
}

// One line of RFC 4180 CSV: cells may be quoted ("Hello, world." or
// "say ""hi"""), so a text with commas fits in one cell; unquoted cells are
// trimmed as above. False if a quote is left open (a cell spanning lines is
// not supported).
inline bool splitQuotedCsvLine(const std::string& line, std::vector<std::string>& cells) {
  cells.clear();
  size_t i = 0;
  const size_t n = line.size();
  while (true) {
    while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::string cell;
    if (i < n && line[i] == '"') {
      bool closed = false;
      for (++i; i < n; ++i) {
        if (line[i] != '"') {
          cell += line[i];
        } else if (i + 1 < n && line[i + 1] == '"') {
          cell += '"', ++i;
        } else {
          closed = true, ++i;
          break;
        }
      }
      if (!closed) return false;
      while (i < n && line[i] != ',') {
        if (line[i] != ' ' && line[i] != '\t' && line[i] != '\r') return false;  // text after the closing quote
        ++i;
      }
    } else {
      const size_t end = line.find(',', i);
      cell = trimCsvCell(line.substr(i, end == std::string::npos ? std::string::npos : end - i));
      i = end == std::string::npos ? n : end;
    }
    cells.push_back(cell);
    if (i >= n) return true;
    ++i;  // the comma
  }
}

// The cell as a finite number; false for anything else (empty, text, nan, inf).
inline bool parseCsvNumber(const std::string& cell, double& value) {
  char* end = nullptr;
  value = std::strtod(cell.c_str(), &end);
  return !cell.empty() && *end == '\0' && std::isfinite(value);
}

// A cell for an error message: control and non-ASCII bytes as \xNN, elided
// past 40 characters (a binary file read as CSV must not reach the terminal raw).
inline std::string printableCell(const std::string& cell) {
  std::string out;
  static const char* hex = "0123456789abcdef";
  for (size_t i = 0; i < cell.size() && out.size() < 40; ++i) {
    const auto c = static_cast<unsigned char>(cell[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out.size() >= 40 ? out + "..." : out;
}

}  // namespace posetalk
