// FFmpeg's error codes as text, for the one-line messages (audio and video).
#pragma once

extern "C" {
#include <libavutil/error.h>
}

#include <string>

namespace posetalk {

inline std::string avError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

}  // namespace posetalk
