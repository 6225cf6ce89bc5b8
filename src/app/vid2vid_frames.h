// The two halves of vid2vid's training pairs, from a dataset speaker's clips:
//   - the clip's video, decoded with libavcodec as it is needed:
//     DATASET/<speaker>/<clip>/video.mp4, or for an imported clip the video
//     it was cut from (its source's "video" and "video_frames"); for
//     synthetic speakers `dataset render-video` makes video.mp4 by
//     rendering the clip's motion with a richer scene (scenes/vid2vid-target.json:
//     another light, a backdrop, a tanned and glossier skin), so that a
//     generator has something to learn;
//   - the conditioning: the same poses and coefficients rendered with the
//     project's renderer and the conditioning scene (the default one unless
//     given) at the video's size, so both line up pixel for pixel.
#pragma once

#include <string>
#include <vector>

#include "src/app/encoding_options.h"
#include "src/pipeline/head_video.h"
#include "src/data/dataset.h"
#include "vid2vid/vid2vid.h"

namespace posetalk {

// Renders every clip of `speaker` (with its audio) into <clip>/video.mp4;
// clips that have one are kept unless `replace`. Returns the clips written.
// `splits` empty: every clip.
int renderClipVideos(const std::string& dataset, const std::string& speaker, const HeadVideoOptions& scene,
                     bool replace, const std::vector<Split>& splits = {});

struct Vid2VidFrameOptions {
  std::string dataset, speaker;
  std::vector<Split> splits;
  HeadVideoOptions conditioning;  // its camera size is set to the video's
  size_t maxFrames = 1600;        // spread evenly over the clips' frames
  size_t runLength = 8;           // consecutive frames per run
  bool progress = true;           // a progress bar (false: training's ranks but the leader's)
};

Vid2VidData loadVid2VidFrames(const Vid2VidFrameOptions& options);

}  // namespace posetalk
