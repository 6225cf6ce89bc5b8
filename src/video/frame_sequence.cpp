#include "src/video/frame_sequence.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <regex>

#include "src/core/error.h"

namespace posetalk {
namespace fs = std::filesystem;
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// A PNG's chunks, walked by their lengths to IEND without decoding: one
// cut short is refused here in posetalk's words. Left to libpng, a
// truncated file is a longjmp out of OpenImageIO's read callback, which
// writes a line of libpng's own to stderr and leaks the message string it
// had made (OpenImageIO 2.4, PNGInput::PngReadCallback; found by
// LeakSanitizer). Files that are not PNGs are left to OpenImageIO.
void checkPngComplete(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  unsigned char head[8];
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!in.read(reinterpret_cast<char*>(head), 8) || !std::equal(head, head + 8, kSignature)) return;
  std::error_code ec;
  const uint64_t size = fs::file_size(file, ec);
  if (ec) return;
  uint64_t at = 8;
  for (;;) {
    unsigned char chunk[8];
    if (at + 12 > size || !in.seekg(std::streamoff(at)) || !in.read(reinterpret_cast<char*>(chunk), 8)) {
      fail("{}: truncated PNG ({} bytes, and no IEND chunk)", file, size);
    }
    const uint64_t length = uint64_t(chunk[0]) << 24 | uint64_t(chunk[1]) << 16 | uint64_t(chunk[2]) << 8 | chunk[3];
    const std::string type(reinterpret_cast<const char*>(chunk + 4), 4);
    if (!std::all_of(type.begin(), type.end(), [](unsigned char c) { return std::isalpha(c); })) {
      fail("{}: damaged PNG (no chunk at byte {})", file, at);
    }
    if (at + 12 + length > size) fail("{}: truncated PNG (it ends inside its {} chunk)", file, type);
    if (type == "IEND") return;
    at += 12 + length;
  }
}

// "frame2" < "frame10": runs of digits compare by value.
bool naturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) &&
        std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;  // "f1" and "f01" compare equal above: keep the order total
}

float srgbEncode(float linear) {
  if (!(linear > 0.0f)) return 0.0f;  // also maps NaN to black
  if (linear >= 1.0f) return 1.0f;
  return linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// The regex for a frame pattern's file name, or "" if it has no frame number.
std::string patternRegex(const std::string& name) {
  static const std::regex hashes("#+");
  static const std::regex printfNumber("%0?([0-9]*)d");
  std::smatch m;
  std::string prefix, suffix;
  if (std::regex_search(name, m, hashes) || std::regex_search(name, m, printfNumber)) {
    prefix = m.prefix();
    suffix = m.suffix();
  } else {
    return "";
  }
  auto escape = [](const std::string& s) {
    static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
    return std::regex_replace(s, special, R"(\$&)");
  };
  return escape(prefix) + "([0-9]+)" + escape(suffix);
}

}  // namespace

bool isFrameImageFile(const std::string& path) {
  std::string ext = lower(fs::path(path).extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".exr";
}

FrameSequence::FrameSequence(const std::string& spec, const std::string& option) {
  std::error_code ec;
  if (fs::is_directory(spec, ec)) {
    for (const auto& entry : fs::directory_iterator(spec, ec)) {
      std::error_code fileEc;  // a dangling link is skipped, not a listing error
      if (entry.is_regular_file(fileEc) && isFrameImageFile(entry.path().string())) {
        paths_.push_back(entry.path().string());
      }
    }
    if (ec) fail("{} {}: cannot list the folder: {}", option, spec, ec.message());
    std::sort(paths_.begin(), paths_.end(), naturalLess);
    if (paths_.empty()) fail("{} {}: the folder holds no frames (PNG, JPEG or EXR files)", option, spec);
  } else {
    fs::path p(spec);
    std::string re = patternRegex(p.filename().string());
    if (re.empty()) {
      if (fs::exists(spec, ec)) {
        failUsage("{} {}: expected a folder of frames or a pattern such as frame.####.png", option,
             spec);
      }
      fail("{} {}: no such folder", option, spec);
    }
    fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec)) fail("{} {}: folder {} does not exist", option, spec, dir.string());
    const std::regex rx(re);
    std::vector<std::pair<long long, std::string>> numbered;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      std::smatch m;
      std::string name = entry.path().filename().string();
      std::error_code fileEc;
      if (entry.is_regular_file(fileEc) && std::regex_match(name, m, rx)) {
        if (m[1].length() > 18) fail("{}: its frame number is too long", entry.path().string());
        numbered.emplace_back(std::stoll(m[1].str()), entry.path().string());
      }
    }
    std::sort(numbered.begin(), numbered.end());
    for (auto& n : numbered) paths_.push_back(n.second);
    if (paths_.empty()) fail("{} {}: no file matches the pattern", option, spec);
  }

  auto in = OIIO::ImageInput::open(paths_[0]);
  if (!in) fail("{}: cannot be read as an image ({})", paths_[0], OIIO::geterror());
  width_ = in->spec().width;
  height_ = in->spec().height;
  if (width_ <= 0 || height_ <= 0) fail("{}: the image has no pixels", paths_[0]);
  if (width_ > 16384 || height_ > 16384) {
    fail("{}: {}x{} is larger than H.264 allows (16384 pixels a side)", paths_[0], width_, height_);
  }
}

namespace {
void checkSize(const std::string& file, const OIIO::ImageSpec& spec, const std::string& first,
               int width, int height) {
  if (spec.width != width || spec.height != height) {
    fail("{}: is {}x{}, but the first frame ({}) is {}x{}; all frames must be the same size", file,
         spec.width, spec.height, first, width, height);
  }
}
}  // namespace

void FrameSequence::checkAll() const {
  for (const std::string& file : paths_) {
    auto in = OIIO::ImageInput::open(file);
    if (!in) fail("{}: cannot be read as an image ({})", file, OIIO::geterror());
    checkSize(file, in->spec(), paths_[0], width_, height_);
  }
}

void FrameSequence::read(size_t i, std::vector<uint8_t>& rgb) const {
  const std::string& file = paths_.at(i);
  checkPngComplete(file);
  auto in = OIIO::ImageInput::open(file);
  if (!in) fail("{}: cannot be read as an image ({})", file, OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  checkSize(file, spec, paths_[0], width_, height_);
  const int nch = spec.nchannels;
  const size_t pixels = size_t(width_) * size_t(height_);
  rgb.resize(pixels * 3);
  // OpenImageIO hands PNG alpha over associated (premultiplied), as EXR
  // stores it, so dropping alpha composites every frame over black.
  auto channel = [nch](size_t px, int c) { return px * size_t(nch) + size_t(nch >= 3 ? c : 0); };

  const bool linear = spec.format.is_floating_point() &&
                      !OIIO::Strutil::iequals(spec.get_string_attribute("oiio:ColorSpace"), "sRGB");
  if (!linear && nch == 3) {  // the common case: straight into the frame, no copy
    if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, rgb.data())) {
      fail("{}: cannot read its pixels ({})", file, in->geterror());
    }
    return;
  }
  if (linear) {
    std::vector<float> data(pixels * size_t(nch));
    if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, data.data())) {
      fail("{}: cannot read its pixels ({})", file, in->geterror());
    }
    for (size_t px = 0; px < pixels; ++px) {
      for (int c = 0; c < 3; ++c) {
        rgb[px * 3 + size_t(c)] =
            static_cast<uint8_t>(std::lround(srgbEncode(data[channel(px, c)]) * 255.0f));
      }
    }
  } else {
    std::vector<uint8_t> data(pixels * size_t(nch));
    if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::UINT8, data.data())) {
      fail("{}: cannot read its pixels ({})", file, in->geterror());
    }
    for (size_t px = 0; px < pixels; ++px) {
      for (int c = 0; c < 3; ++c) rgb[px * 3 + size_t(c)] = data[channel(px, c)];
    }
  }
}

struct FramePrefetcher::Impl {
  const FrameSequence& frames;
  size_t ahead;
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<std::vector<uint8_t>> ready;  // frames next, next+1, ...
  size_t next = 0;                         // index of ready.front()
  std::exception_ptr error;                // for frame next + ready.size()
  bool stop = false;
  std::vector<uint8_t> current;
  size_t currentIndex = size_t(-1);
  std::thread worker;

  Impl(const FrameSequence& f, size_t a) : frames(f), ahead(std::max<size_t>(a, 1)) {
    worker = std::thread([this] { run(); });
  }

  void run() {
    for (size_t i = 0; i < frames.size(); ++i) {
      std::vector<uint8_t> rgb;
      std::exception_ptr failure;
      try {
        frames.read(i, rgb);
      } catch (...) {
        failure = std::current_exception();
      }
      std::unique_lock<std::mutex> lock(mutex);
      if (failure) {
        error = failure;
        changed.notify_all();
        return;
      }
      changed.wait(lock, [&] { return stop || ready.size() < ahead; });
      if (stop) return;
      ready.push_back(std::move(rgb));
      changed.notify_all();
    }
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    changed.notify_all();
    worker.join();
  }
};

FramePrefetcher::FramePrefetcher(const FrameSequence& frames, size_t ahead)
    : impl_(std::make_unique<Impl>(frames, ahead)) {}

FramePrefetcher::~FramePrefetcher() = default;

const std::vector<uint8_t>& FramePrefetcher::get(size_t i) {
  Impl& d = *impl_;
  i = std::min(i, d.frames.size() - 1);
  if (i == d.currentIndex) return d.current;
  POSETALK_CHECK(d.currentIndex == size_t(-1) || i > d.currentIndex);
  std::unique_lock<std::mutex> lock(d.mutex);
  for (;;) {
    while (!d.ready.empty() && d.next < i) {  // skip frames not asked for
      d.ready.pop_front();
      ++d.next;
      d.changed.notify_all();
    }
    if (!d.ready.empty()) break;
    if (d.error) std::rethrow_exception(d.error);
    d.changed.wait(lock);
  }
  d.current = std::move(d.ready.front());
  d.ready.pop_front();
  d.currentIndex = d.next++;
  d.changed.notify_all();
  return d.current;
}

}  // namespace posetalk
