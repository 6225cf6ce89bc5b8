// A video frame rate as a fraction (30000/1001 stays exact).
#pragma once

namespace posetalk {

struct FrameRate {
  int num = 30, den = 1;
  double value() const { return double(num) / den; }
};

}  // namespace posetalk
