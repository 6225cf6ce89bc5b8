#include "src/export/motion_exports.h"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "src/core/error.h"
#include "src/core/frame_pattern.h"
#include "src/export/gltf_export.h"
#include "src/export/live_link_csv.h"
#include "src/export/obj_sequence.h"
#include "src/export/tracker_exports.h"
#include "src/core/npy.h"

namespace posetalk {
namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

void writeBytes(const AtomicOutput& out, const std::string& option, const std::string& bytes) {
  std::FILE* f = std::fopen(out.temp().c_str(), "wb");
  if (!f) fail("{} {}: cannot write: {}", option, out.target(), std::strerror(errno));
  const size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
  const int writeErrno = errno;
  if (std::fclose(f) != 0 || written != bytes.size()) {
    fail("{} {}: cannot write: {}", option, out.target(), std::strerror(written != bytes.size() ? writeErrno : errno));
  }
}

const char* formatName(ExportFormat f) {
  switch (f) {
    case ExportFormat::kGltfBinary: return "glTF 2.0 binary";
    case ExportFormat::kLiveLinkCsv: return "Live Link Face CSV";
    case ExportFormat::kOpenFaceCsv: return "OpenFace CSV";
    case ExportFormat::kDeep3dVectors: return "Deep3DFaceRecon 257-vectors";
    case ExportFormat::kObjSequence: return "OBJ sequence";
    case ExportFormat::kPlySequence: return "PLY sequence";
  }
  return "?";
}

}  // namespace

ExportFormat exportFormatOf(const std::string& path, const std::string& option) {
  const std::string ext = lowerExtension(path);
  if (ext == ".glb") return ExportFormat::kGltfBinary;
  if (ext == ".csv") {
    // Two CSVs: Live Link's curves, or OpenFace's poses by the inner extension.
    std::string stem = std::filesystem::path(path).stem().string();
    for (char& c : stem) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool openFace = stem.size() >= 9 && stem.compare(stem.size() - 9, 9, ".openface") == 0;
    return openFace ? ExportFormat::kOpenFaceCsv : ExportFormat::kLiveLinkCsv;
  }
  if (ext == ".npy") return ExportFormat::kDeep3dVectors;
  if (ext == ".obj" || ext == ".ply") {
    if (!hasFrameNumber(path)) {
      failUsage("{} {}: a mesh sequence needs a frame number in the name, e.g. frame.####{}", option, path, ext);
    }
    return ext == ".obj" ? ExportFormat::kObjSequence : ExportFormat::kPlySequence;
  }
  failUsage("{} {}: cannot export to {}; expected .glb (glTF 2.0), .csv (Live Link Face), .openface.csv (OpenFace), "
            ".npy (Deep3DFaceRecon 257-vectors), frame.####.obj or frame.####.ply", option,
            path, ext.empty() ? "a name without an extension" : ext + " files");
}

MotionExports::MotionExports(const std::vector<std::string>& paths, const std::string& option) : option_(option) {
  for (const std::string& path : paths) {
    for (const Output& o : outputs_) {
      if (o.path == path) failUsage("{} {}: given twice", option, path);
    }
    Output o;
    o.path = path;
    o.format = exportFormatOf(path, option);
    // Frame 1 stands for the sequence: its folder made, writable.
    const bool sequence = o.format == ExportFormat::kObjSequence || o.format == ExportFormat::kPlySequence;
    const std::string first = sequence ? framePath(path, 1) : path;
    o.file = std::make_unique<AtomicOutput>(first, option, OutputAccess::Sequential);
    outputs_.push_back(std::move(o));
  }
}

MotionExports::~MotionExports() = default;

void MotionExports::check(const MorphableModel& model) const {
  for (const Output& o : outputs_) {
    if (o.format != ExportFormat::kDeep3dVectors) continue;
    try {
      requireDeep3dFit(model);
    } catch (const Error& e) {
      fail("{} {}: {}", option_, o.path, e.what());
    }
  }
}

void MotionExports::write(const MorphableModel& model, const ExportTake& take) {
  check(model);
  take.validate(model, "the take");
  framesWritten_ = take.frames();
  std::string gltf, csv;  // made once even if asked for twice under other names
  std::vector<float> vertices;
  Eigen::VectorXf neutral;
  for (Output& o : outputs_) {
    switch (o.format) {
      case ExportFormat::kGltfBinary:
        if (gltf.empty()) gltf = gltfBinary(model, take);
        writeBytes(*o.file, option_, gltf);
        break;
      case ExportFormat::kLiveLinkCsv:
        if (csv.empty()) csv = liveLinkCsvText(model, take);
        writeBytes(*o.file, option_, csv);
        break;
      case ExportFormat::kOpenFaceCsv:
        writeBytes(*o.file, option_, openFaceCsvText(take));
        break;
      case ExportFormat::kDeep3dVectors: {
        const std::vector<float> v = deep3dVectors(model, take);
        writeBytes(*o.file, option_, npyBytes(v.data(), {size_t(take.frames()), size_t(kDeep3dVectorSize)}));
        break;
      }
      case ExportFormat::kObjSequence:
      case ExportFormat::kPlySequence: {
        if (neutral.size() == 0) neutral = model.evaluate(take.identity, Eigen::VectorXf::Zero(model.expressionCount()));
        o.frames.clear();
        o.frames.push_back(std::move(o.file));
        for (int64_t i = 0; i < take.frames(); ++i) {
          if (i > 0) o.frames.push_back(std::make_unique<AtomicOutput>(framePath(o.path, i + 1), option_, OutputAccess::Sequential));
          sceneVertices(model, neutral, take, i, vertices);
          writeBytes(*o.frames.back(), option_,
                     o.format == ExportFormat::kObjSequence ? objText(model, vertices, i + 1) : plyBinary(model, vertices, i + 1));
        }
        break;
      }
    }
  }
}

void MotionExports::commit() {
  for (Output& o : outputs_) {
    if (o.file) o.file->commit();
    for (auto& f : o.frames) f->commit();
  }
}

std::vector<std::string> MotionExports::summary() const {
  std::vector<std::string> lines;
  for (const Output& o : outputs_) {
    lines.push_back(fmt::format("{} ({}, {} frames)", o.path, formatName(o.format), framesWritten_));
  }
  return lines;
}

}  // namespace posetalk
