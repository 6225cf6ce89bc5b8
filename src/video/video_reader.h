// Decoding a video's frames to RGB8 with libavformat/libavcodec/swscale, one
// frame at a time (memory does not grow with the video's length): the
// "real video" side of vid2vid's training pairs.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace posetalk {

class VideoReader {
 public:
  // Throws Error naming `path` if it cannot be opened or has no video stream.
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  int width() const;
  int height() const;
  double fps() const;
  // The next frame in presentation order as width*height*3 RGB bytes (rows
  // top first); false at the end of the video.
  bool next(std::vector<uint8_t>& rgb);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posetalk
