#include "src/video/av_sync.h"

#include <algorithm>
#include <vector>

#include "src/core/error.h"

namespace posetalk {

SyncedWriteStats writeSynchronized(Mp4Writer& writer,
                                   const std::function<size_t(float*, size_t)>& readAudio,
                                   const std::function<const uint8_t*(int64_t)>& frameAt,
                                   const std::function<void(int64_t)>& progress) {
  const Mp4WriterSettings& s = writer.settings();
  POSETALK_CHECK(s.audioChannels > 0);
  const int64_t rate = s.audioSampleRate, num = s.fps.num, den = s.fps.den;
  constexpr size_t kChunk = 4096;
  std::vector<float> buffer(kChunk * size_t(s.audioChannels));

  SyncedWriteStats stats;
  bool audioEnded = false;
  for (int64_t i = 0;; ++i) {
    // Frame i covers [i/fps, (i+1)/fps): read the audio up to its end first.
    const int64_t needed = ((i + 1) * rate * den + num - 1) / num;
    while (!audioEnded && stats.audioFrames < needed) {
      size_t want = std::min<size_t>(kChunk, size_t(needed - stats.audioFrames));
      size_t got = readAudio(buffer.data(), want);
      if (got == 0) {
        audioEnded = true;
        break;
      }
      writer.writeAudio(buffer.data(), got);
      stats.audioFrames += int64_t(got);
    }
    // Integer test of i/fps >= samples/rate: frame i would start after the sound.
    if (audioEnded && i * rate * den >= stats.audioFrames * num) break;
    const int stride = s.width * 3;
    writer.writeFrame(frameAt(i), stride);
    stats.frames = i + 1;
    if (progress) progress(stats.frames);
  }
  return stats;
}

}  // namespace posetalk
