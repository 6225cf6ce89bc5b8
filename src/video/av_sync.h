// Writing video and sound in lockstep, so neither stream runs ahead of the
// other and nothing is buffered beyond a frame's worth of audio.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>

#include "src/video/mp4_writer.h"

namespace posetalk {

struct SyncedWriteStats {
  int64_t frames = 0;       // video frames written
  int64_t audioFrames = 0;  // audio sample frames written
};

// Reads audio with `readAudio(buffer, maxFrames)` (interleaved, the writer's
// rate and channels; returns 0 at the end) and asks `frameAt(i)` for frame i
// (width*height*3 RGB bytes) for as long as frame i starts before the audio
// ends: the video gets ceil(duration * fps) frames, so its duration matches
// the audio's within one frame. `progress(i)` is called after each frame.
//
// With a range, only frames [first, end) of that timeline are written, with
// the audio from frame first's start to frame end's (the samples before are
// read and dropped): a chunk of the whole video that, joined to the chunks
// before and after it, gives the whole timeline sample for sample. frameAt
// is still asked for frame i by its number in the whole timeline.
struct FrameRange {
  int64_t first = 0;
  int64_t end = INT64_MAX;
};

SyncedWriteStats writeSynchronized(Mp4Writer& writer,
                                   const std::function<size_t(float*, size_t)>& readAudio,
                                   const std::function<const uint8_t*(int64_t)>& frameAt,
                                   const std::function<void(int64_t)>& progress = {}, FrameRange range = {});

}  // namespace posetalk
