// A numbered sequence of image files (PNG, JPEG, EXR), as `posetalk mux` and
// render farms produce them, read as 8-bit sRGB frames with OpenImageIO.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace posetalk {

class FrameSequence {
 public:
  // `spec` is a folder (every PNG/JPEG/EXR file in it, in natural order:
  // frame2 before frame10) or a pattern whose frame number is written as a run
  // of '#' (frame.####.png) or printf-style (frame.%04d.png). Reads the first
  // frame's size. Throws Error naming `option` when nothing matches.
  explicit FrameSequence(const std::string& spec, const std::string& option = "--frames");

  size_t size() const { return paths_.size(); }
  const std::string& path(size_t i) const { return paths_[i]; }
  int width() const { return width_; }
  int height() const { return height_; }

  // Reads frame i into `rgb` (width*height*3 bytes). Linear float images
  // (EXR) are encoded to sRGB; alpha is dropped (composited over black), grey
  // is replicated. Throws Error naming the file if it cannot be read or its
  // size differs from the first frame's.
  void read(size_t i, std::vector<uint8_t>& rgb) const;

  // Opens every frame's header (not its pixels) and throws Error naming the
  // first that cannot be read or differs in size, before any work starts.
  void checkAll() const;

 private:
  std::vector<std::string> paths_;
  int width_ = 0, height_ = 0;
};

// Reads a FrameSequence in order on a background thread, a few frames ahead
// of the encoder, so PNG decoding and H.264 encoding overlap. The frames and
// their order are the same as reading them one by one; an error reading a
// frame is thrown by the get() that asks for it.
class FramePrefetcher {
 public:
  explicit FramePrefetcher(const FrameSequence& frames, size_t ahead = 4);
  ~FramePrefetcher();
  FramePrefetcher(const FramePrefetcher&) = delete;
  FramePrefetcher& operator=(const FramePrefetcher&) = delete;
  // Frame i (i never decreasing between calls; past the end, the last frame).
  const std::vector<uint8_t>& get(size_t i);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// True for the extensions a frame may have (.png, .jpg, .jpeg, .exr; any case).
bool isFrameImageFile(const std::string& path);

}  // namespace posetalk
