#include "src/pipeline/synth.h"

#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

#include "renderer/image_output.h"
#include "src/core/error.h"
#include "src/export/motion_exports.h"
#include "src/motion/learned_motion.h"
#include "src/motion/loudness_motion.h"
#include "src/pipeline/defaults.h"
#include "vid2vid/vid2vid.h"

namespace posetalk {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A finished frame and the motion it shows (the exports take it from here,
// so they hold exactly the frames the video has).
struct FrameSlot {
  std::vector<uint8_t> rgb;
  HeadPose pose;
  Eigen::VectorXf identity, expression;
};

// Frames made ahead of the encoder, in a ring of a few slots: the render
// thread fills slot i % n once the encoder has let go of frame i - n; the
// encoder takes frame i once it is published. Either side can end it: the
// encoder by stop() when the sound has ended (the render thread may have
// made a frame or two too many, which nobody sees), the render thread by
// fail() with its exception, which the encoder rethrows.
class FrameRing {
 public:
  explicit FrameRing(size_t slots) : slots_(slots) {}

  FrameSlot* acquire(int64_t i) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return stopped_ || i - released_ < int64_t(slots_.size()); });
    return stopped_ ? nullptr : &slots_[size_t(i) % slots_.size()];
  }
  void publish(int64_t i) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      published_ = i + 1;
    }
    changed_.notify_all();
  }
  void fail(std::exception_ptr error) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::move(error);
    }
    changed_.notify_all();
  }
  // Frame i, once made; the time spent waiting for it is added to `waited`.
  const FrameSlot& take(int64_t i, double& waited) {
    std::unique_lock<std::mutex> lock(mutex_);
    const Clock::time_point start = Clock::now();
    changed_.wait(lock, [&] { return published_ > i || error_; });
    waited += since(start);
    if (published_ <= i) std::rethrow_exception(error_);
    return slots_[size_t(i) % slots_.size()];
  }
  void release(int64_t i) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      released_ = i + 1;
    }
    changed_.notify_all();
  }
  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopped_ = true;
    }
    changed_.notify_all();
  }

 private:
  std::vector<FrameSlot> slots_;
  std::mutex mutex_;
  std::condition_variable changed_;
  int64_t published_ = 0, released_ = 0;
  bool stopped_ = false;
  std::exception_ptr error_;
};

// Three slots: one being encoded, one ready, one being rendered.
constexpr size_t kFramesAhead = 3;

}  // namespace

struct SynthSession::Entry {
  HeadVideoOptions options;
  std::unique_ptr<HeadVideo> head;
};

SynthSession::SynthSession() = default;
SynthSession::~SynthSession() = default;

HeadVideo& SynthSession::head(const HeadVideoOptions& o) {
  for (const auto& e : heads_) {
    const HeadVideoOptions& k = e->options;
    if (k.scene == o.scene && k.overrides == o.overrides && k.model == o.model && k.threads == o.threads && k.seed == o.seed) {
      return *e->head;
    }
  }
  auto e = std::make_unique<Entry>();
  e->head = std::make_unique<HeadVideo>(o);  // fails before anything is kept
  e->options = o;
  heads_.push_back(std::move(e));
  return *heads_.back()->head;
}

SynthResult synthesize(const SynthOptions& o, SynthSession* session) {
  const Clock::time_point start = Clock::now();
  const FrameRate fps = parseFrameRate(o.encoding.fps);
  LearnedMotionOptions learned;
  learned.speaker = o.speaker;
  learned.fps = fps.value();
  learned.threads = o.threads;
  learned.seed = o.seed.value_or(0);
  learned.lipClosures = o.lipClosures;
  learned.postfilter = o.postfilter;
  const std::string& pm = o.poseModel;
  if (pm == "mean" || pm == "random" || pm == "nn") learned.poseBaseline = pm;
  if (!o.data.empty() && pm != "random" && pm != "nn") fail("--data: only for --pose-model random or nn");
  learned.dataset = o.data;
  learned.poseModel = pm == "posegan" || pm == "mean" ? shippedPoseModel(o.speaker, "--speaker", "--pose-model FILE")
                      : pm == "cnn"                   ? shippedModel("cnn.pose", "--pose-model")
                      : learned.poseBaseline.empty()  ? pm
                                                      : "";
  const bool loudness = o.faceModel == "loudness";
  // The jaw that follows the loudness needs no face model: any head can use it.
  learned.faceModel = loudness ? "" : o.faceModel == "pgface" ? shippedModel("pgface.face", "--face-model") : o.faceModel;

  // The speech (espeak-ng's, for --text), the sound track the video will
  // carry and what the models hear in it do not depend on the head: they are
  // made on a thread of their own while the head is (the built-in head takes
  // half a second; the recognizer runs on one core). A usage error (--data,
  // a --speaker without a shipped model) is reported above, before any work;
  // then a bad scene or face model; a bad audio file's or motion model's
  // comes out at get() below.
  struct Sound {
    std::unique_ptr<TemporarySpeechFile> speech;
    std::string path;
    std::unique_ptr<TemporarySoundTrack> track;
    std::unique_ptr<LearnedMotion> motion;  // not yet fitted to the head
    double seconds = 0, motionSeconds = 0;
  };
  // If the head fails first, the job is abandoned: the future's destructor
  // waits for it, and the models' hearing (seconds for a long recording) is
  // not worth waiting for.
  std::atomic<bool> abandoned{false};
  std::future<Sound> soundJob = std::async(std::launch::async, [&o, &learned, &abandoned] {
    Sound sound;
    sound.path = audioOrSpeech(o.audio, o.text, sound.speech);
    Clock::time_point t = Clock::now();
    sound.track = std::make_unique<TemporarySoundTrack>(sound.path, o.encoding);
    sound.seconds = since(t);
    if (abandoned) return sound;
    // The models listen to the sound the video will carry (see TemporarySoundTrack).
    LearnedMotionOptions heard = learned;
    heard.audio = sound.track->path();
    t = Clock::now();
    sound.motion = std::make_unique<LearnedMotion>(heard);
    sound.motionSeconds = since(t);
    return sound;
  });
  struct Abandon {
    std::atomic<bool>& flag;
    ~Abandon() { flag = true; }  // before the future's destructor waits
  } abandonOnError{abandoned};
  HeadVideoOptions video = o.video;
  video.threads = o.threads;
  video.seed = o.seed;
  if (o.width) video.overrides.push_back("camera.width=" + std::to_string(o.width));
  if (o.height) video.overrides.push_back("camera.height=" + std::to_string(o.height));
  std::unique_ptr<HeadVideo> own;
  // A bad scene or model fails here, before any work.
  HeadVideo& head = session ? session->head(video) : *(own = std::make_unique<HeadVideo>(video));
  MotionExports exports(o.exports, "--export");  // and a bad or unwritable export
  exports.check(head.model());
  const int width = head.scene().render.camera.width, height = head.scene().render.camera.height;
  const bool chunk = o.frames.first > 0 || o.frames.end != INT64_MAX;
  if (chunk && !o.vid2vid.empty()) {
    failUsage("--frames: not with --vid2vid (a generated frame depends on every frame before it)");
  }
  std::unique_ptr<Vid2VidGenerator> refine;
  if (!o.vid2vid.empty()) {
    refine = std::make_unique<Vid2VidGenerator>(o.vid2vid, o.threads);  // the same bytes for any threads
    refine->check(width, height);
  }

  SynthResult result;
  Sound sound = soundJob.get();
  const std::string& audioPath = sound.path;
  result.soundTrack = sound.seconds;  // its own time, beside the head's making
  result.poseSource = learned.poseModel.empty() || pm == "mean" ? pm : learned.poseModel;
  result.faceSource = loudness ? "loudness-driven jaw" : learned.faceModel;
  Clock::time_point stage = Clock::now();
  LearnedMotion& motion = *sound.motion;
  motion.fitTo(head.model());
  result.motion = sound.motionSeconds + since(stage);
  std::unique_ptr<LoudnessMotion> jaw;
  if (loudness) jaw = std::make_unique<LoudnessMotion>(audioPath, head.model(), head.restPose(), fps.value(), head.scene().render.seed);

  // The render thread: frames in order, each finished to the encoder's RGB.
  FrameRing ring(kFramesAhead);
  double renderBusy = 0;
  std::thread renderer([&] {
    try {
      std::vector<uint8_t> rendered;
      // The loudness-driven jaw follows the sound with some lag: step it through the frames before a chunk.
      for (int64_t i = 0; jaw && i < o.frames.first; ++i) jaw->frame(i);
      for (int64_t i = o.frames.first;; ++i) {
        FrameSlot* slot = ring.acquire(i - o.frames.first);
        if (!slot) return;
        const Clock::time_point frameStart = Clock::now();
        const FrameMotion m = motion.frame(i);
        slot->pose = m.pose;
        slot->identity = m.identity;
        slot->expression = jaw ? jaw->frame(i).expression : m.expression;
        const Framebuffer& frame = head.render(i, slot->pose, slot->identity, slot->expression);
        if (refine) {
          toSrgb8(frame, rendered);
          refine->next(rendered.data(), width, height, slot->rgb);  // in order: the temporal input is the last frame
        } else {
          toSrgb8(frame, slot->rgb);
        }
        renderBusy += since(frameStart);
        ring.publish(i - o.frames.first);
      }
    } catch (...) {
      ring.fail(std::current_exception());
    }
  });
  // However the encoding ends, the render thread is stopped and joined.
  struct Join {
    FrameRing& ring;
    std::thread& thread;
    void now() {
      if (!thread.joinable()) return;
      ring.stop();
      thread.join();
    }
    ~Join() { now(); }
  } join{ring, renderer};

  ExportTake take;  // what the video shows, frame by frame, for the exports
  take.fps = fps.value();
  MuxJob job;
  job.audioPath = audioPath;
  job.outputPath = o.output;
  job.width = width;
  job.height = height;
  job.encoding = o.encoding;
  job.progressLabel = o.progressLabel;
  job.frames = o.frames;
  job.frameAt = [&](int64_t i) {
    const int64_t k = i - o.frames.first;  // the ring counts from the chunk's first frame
    if (k > 0) ring.release(k - 1);       // the writer has converted the frame before
    const FrameSlot& slot = ring.take(k, result.waitingForFrames);
    if (!exports.empty()) {
      if (k == 0) take.identity = slot.identity;  // one face shape for the whole video
      take.add(slot.pose, slot.expression);
    }
    return slot.rgb.data();
  };
  job.beforeFinish = [&] {
    if (!exports.empty()) exports.write(head.model(), take);
  };
  stage = Clock::now();
  const MuxResult r = runMux(job);
  exports.commit();
  result.encoding = since(stage);
  join.now();
  result.rendering = renderBusy;
  result.frames = r.frames;
  result.videoSeconds = r.videoSeconds;
  result.exportSummary = exports.summary();
  result.total = since(start);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  result.peakMemoryMB = double(usage.ru_maxrss) / 1024;
  return result;
}

}  // namespace posetalk
