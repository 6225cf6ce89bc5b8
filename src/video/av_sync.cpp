#include "src/video/av_sync.h"

#include <algorithm>
#include <vector>

#include "src/core/error.h"

namespace posetalk {

SyncedWriteStats writeSynchronized(Mp4Writer& writer,
                                   const std::function<size_t(float*, size_t)>& readAudio,
                                   const std::function<const uint8_t*(int64_t)>& frameAt,
                                   const std::function<void(int64_t)>& progress, FrameRange range) {
  const Mp4WriterSettings& s = writer.settings();
  POSETALK_CHECK(s.audioChannels > 0);
  POSETALK_CHECK(range.first >= 0 && range.first <= range.end);
  const int64_t rate = s.audioSampleRate, num = s.fps.num, den = s.fps.den;
  constexpr size_t kChunk = 4096;
  std::vector<float> buffer(kChunk * size_t(s.audioChannels));
  // The first sample of frame i: frame i covers [i/fps, (i+1)/fps).
  auto startOf = [&](int64_t i) { return (i * rate * den + num - 1) / num; };

  SyncedWriteStats stats;
  int64_t read = 0;  // samples read from the start of the audio
  bool audioEnded = false;
  auto readUpTo = [&](int64_t needed, bool keep) {
    while (!audioEnded && read < needed) {
      const size_t want = std::min<size_t>(kChunk, size_t(needed - read));
      const size_t got = readAudio(buffer.data(), want);
      if (got == 0) {
        audioEnded = true;
        break;
      }
      if (keep) {
        writer.writeAudio(buffer.data(), got);
        stats.audioFrames += int64_t(got);
      }
      read += int64_t(got);
    }
  };
  readUpTo(startOf(range.first), false);
  for (int64_t i = range.first; i < range.end; ++i) {
    readUpTo(startOf(i + 1), true);  // the audio up to frame i's end first
    // Integer test of i/fps >= samples/rate: frame i would start after the sound.
    if (audioEnded && i * rate * den >= read * num) break;
    const int stride = s.width * 3;
    writer.writeFrame(frameAt(i), stride);
    stats.frames = i - range.first + 1;
    if (progress) progress(stats.frames);
  }
  return stats;
}

}  // namespace posetalk
