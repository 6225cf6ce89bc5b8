// Writing a take to every export file asked for, as `posetalk export` and
// `synth --export` do: the format by the file name, all or nothing.
//
//   .glb               glTF 2.0 binary (gltf_export.h)
//   .csv               ARKit curves in Live Link Face's layout (live_link_csv.h)
//   .openface.csv      head poses as OpenFace 2.0's FeatureExtraction CSV (tracker_exports.h)
//   .npy               Deep3DFaceRecon 257-vectors, [frames, 257] (tracker_exports.h)
//   frame.####.obj     one OBJ per frame (obj_sequence.h); %04d works too
//   frame.####.ply     one binary PLY per frame (tracker_exports.h)
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "src/core/atomic_output.h"
#include "src/export/take.h"

namespace posetalk {

enum class ExportFormat { kGltfBinary, kLiveLinkCsv, kOpenFaceCsv, kDeep3dVectors, kObjSequence, kPlySequence };

// The format `path` asks for by its extension (any case). A UsageError
// "<option> <path>: ..." for an extension posetalk does not export.
ExportFormat exportFormatOf(const std::string& path, const std::string& option);

class MotionExports {
 public:
  // Checks every path's format and that it can be written (each output's
  // folder is made and a temporary file created, as AtomicOutput does), so a
  // bad path fails before the work that the export is of; throws naming
  // `option` and the path.
  MotionExports(const std::vector<std::string>& paths, const std::string& option);
  ~MotionExports();
  bool empty() const { return outputs_.empty(); }

  // Throws naming the option and path if a format cannot hold this model's
  // motion (a model with more modes than Deep3DFaceRecon's 257-vector has),
  // so that synth finds out before it renders.
  void check(const MorphableModel& model) const;
  // Writes every file of the take under its temporary name (an Error naming
  // the option and path on a full disk); nothing is at the paths yet.
  void write(const MorphableModel& model, const ExportTake& take);
  // Puts them all in place. Until then, and if this object goes before,
  // no path has been touched.
  void commit();

  // What was written: "take.glb (glTF, 120 frames)" lines, for a note.
  std::vector<std::string> summary() const;

 private:
  struct Output {
    std::string path;
    ExportFormat format;
    std::unique_ptr<AtomicOutput> file;                // one file
    std::vector<std::unique_ptr<AtomicOutput>> frames;  // an OBJ or PLY sequence, once written
  };
  std::string option_;
  std::vector<Output> outputs_;
  int64_t framesWritten_ = 0;
};

}  // namespace posetalk
