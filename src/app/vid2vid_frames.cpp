#include "src/app/vid2vid_frames.h"

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <filesystem>

#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/data/pose_preprocessing.h"
#include "src/video/video_reader.h"

namespace posetalk {
namespace fs = std::filesystem;
namespace {

const DatasetSpeaker& speakerOf(const DatasetInfo& info, const std::string& dataset, const std::string& name) {
  const DatasetSpeaker* s = info.speaker(name);
  if (!s) fail("--speaker {}: not in {} (it has {})", name, dataset, fmt::join(info.speakerNames(), ", "));
  return *s;
}

// Frame t's face: the clip's coefficients split into identity and expression.
void coefficientsAt(const ClipArrays& a, size_t t, int identityDims, Eigen::VectorXf& id, Eigen::VectorXf& ex) {
  const size_t k = a.coefficients.cols();
  id = Eigen::Map<const Eigen::VectorXf>(&a.coefficients.data[t * k], identityDims);
  ex = Eigen::Map<const Eigen::VectorXf>(&a.coefficients.data[t * k + size_t(identityDims)], Eigen::Index(k) - identityDims);
}

void checkModel(const HeadVideo& head, const DatasetInfo& info, const std::string& dataset) {
  if (head.model().identityCount() != info.identityDims || head.model().expressionCount() != info.expressionDims) {
    fail("--scene: its model has {} identity + {} expression modes, {}'s coefficients drive {} + {} ({})",
         head.model().identityCount(), head.model().expressionCount(), dataset, info.identityDims, info.expressionDims,
         info.model);
  }
}

// Where a clip's video frames are: its own video.mp4 (render-video), or the
// video an imported clip was cut from, from the first frame the tracker kept
// (the source's "video_frames", OpenFace's 1-based numbers).
struct ClipVideo {
  std::string path;
  size_t skip = 0;
};

ClipVideo clipVideo(const std::string& dataset, const DatasetSpeaker& s, const DatasetClip& c) {
  const std::string own = clipPath(dataset, s.name, c.name) + "/video.mp4";
  if (fs::exists(own)) return {own, 0};
  const auto video = c.source.find("video"), frames = c.source.find("video_frames");
  if (video != c.source.end() && frames != c.source.end()) {
    if (!fs::exists(video->second)) {
      fail("{}/{}: its source video {} is gone (vid2vid learns from it)", s.name, c.name, video->second);
    }
    const long first = std::atol(frames->second.c_str());
    if (first < 1) fail("{}/{}: video_frames {}: expected FIRST-LAST frame numbers", s.name, c.name, frames->second);
    return {video->second, size_t(first - 1)};
  }
  fail("{}: missing: vid2vid learns from the clip's video (for a synthetic speaker make it with "
       "`posetalk dataset render-video --data {} --speaker {}`)",
       own, dataset, s.name);
}

}  // namespace

int renderClipVideos(const std::string& dataset, const std::string& speaker, const HeadVideoOptions& scene,
                     bool replace, const std::vector<Split>& splits) {
  const DatasetInfo info = readDataset(dataset);
  const DatasetSpeaker& s = speakerOf(info, dataset, speaker);
  HeadVideo head(scene);
  checkModel(head, info, dataset);
  int written = 0;
  for (const DatasetClip& c : s.clips) {
    const std::string dir = clipPath(dataset, s.name, c.name), out = dir + "/video.mp4";
    if (fs::exists(out) && !replace) continue;
    if (!splits.empty() && std::find(splits.begin(), splits.end(), c.split) == splits.end()) continue;
    const ClipArrays a = readClip(dataset, info, s, c);
    const std::vector<HeadPose> poses = posesFromNpy(a.poses);
    Eigen::VectorXf id, ex;
    MuxJob job;
    job.audioPath = dir + "/audio.wav";
    job.outputPath = out;
    job.width = head.scene().render.camera.width;
    job.height = head.scene().render.camera.height;
    job.encoding.fps = fmt::format("{}/{}", info.fpsNum, info.fpsDen);
    job.encoding.crf = 12;  // near-lossless: these frames are training targets
    job.progressLabel = "render-video " + s.name + "/" + c.name;
    job.frameAt = [&](int64_t i) {
      const size_t t = std::min(size_t(std::max<int64_t>(0, i)), poses.size() - 1);
      coefficientsAt(a, t, info.identityDims, id, ex);
      return head.renderRgb8(i, poses[t], id, ex);
    };
    runMux(job);
    ++written;
  }
  return written;
}

Vid2VidData loadVid2VidFrames(const Vid2VidFrameOptions& o) {
  const DatasetInfo info = readDataset(o.dataset);
  const DatasetSpeaker& s = speakerOf(info, o.dataset, o.speaker);
  std::vector<std::pair<const DatasetClip*, ClipVideo>> clips;  // every video found before any work
  size_t total = 0;
  for (const DatasetClip& c : s.clips) {
    if (std::find(o.splits.begin(), o.splits.end(), c.split) == o.splits.end()) continue;
    const ClipVideo video = clipVideo(o.dataset, s, c);
    if (c.frames >= o.runLength) clips.push_back({&c, video}), total += c.frames;
  }
  if (clips.empty()) fail("{}: speaker {} has no clips of at least {} frames in these splits", o.dataset, s.name, o.runLength);
  // Runs start every `step` frames of the clips laid end to end.
  const size_t runs = std::max<size_t>(1, o.maxFrames / o.runLength);
  const size_t step = std::max(o.runLength, total / runs);

  Vid2VidData data;
  std::unique_ptr<HeadVideo> head;
  ProgressBar bar("vid2vid frames", int64_t(std::min(total, runs * o.runLength)), "frames", o.progress);
  size_t offset = 0, done = 0;  // of the clip's first frame in the laid-out timeline
  std::vector<uint8_t> frame;
  for (const auto& [c, source] : clips) {
    std::vector<size_t> starts;
    for (size_t p = (offset + step - 1) / step * step; p < offset + c->frames; p += step) {
      if (p - offset + o.runLength <= c->frames && data.runs.size() + starts.size() < runs) starts.push_back(p - offset);
    }
    offset += c->frames;
    if (starts.empty()) continue;
    const std::string& video = source.path;
    VideoReader reader(video);
    for (size_t k = 0; k < source.skip; ++k) {
      if (!reader.next(frame)) fail("{}: ends before frame {}, where clip {} starts", video, source.skip + 1, c->name);
    }
    if (!head) {
      data.width = reader.width(), data.height = reader.height();
      HeadVideoOptions scene = o.conditioning;
      scene.overrides.push_back("camera.width=" + std::to_string(data.width));
      scene.overrides.push_back("camera.height=" + std::to_string(data.height));
      head = std::make_unique<HeadVideo>(scene);
      checkModel(*head, info, o.dataset);
    } else if (reader.width() != data.width || reader.height() != data.height) {
      fail("{}: is {}x{}, the speaker's other videos are {}x{}", video, reader.width(), reader.height(), data.width,
           data.height);
    }
    const ClipArrays a = readClip(o.dataset, info, s, *c);
    const std::vector<HeadPose> poses = posesFromNpy(a.poses);
    Eigen::VectorXf id, ex;
    size_t t = 0;
    for (size_t begin : starts) {
      Vid2VidRun run;
      for (; t < begin + o.runLength; ++t) {
        if (!reader.next(frame)) fail("{}: ends at frame {}, clip {} has {} frames", video, source.skip + t, c->name, c->frames);
        if (t < begin) continue;
        coefficientsAt(a, t, info.identityDims, id, ex);
        const uint8_t* rgb = head->renderRgb8(int64_t(t), poses[t], id, ex);
        run.renders.insert(run.renders.end(), rgb, rgb + frame.size());
        run.targets.insert(run.targets.end(), frame.begin(), frame.end());
        run.mouth.push_back(head->regionBox("lips"));
        bar.update(int64_t(++done));
      }
      data.runs.push_back(std::move(run));
    }
  }
  bar.finish();
  return data;
}

}  // namespace posetalk
