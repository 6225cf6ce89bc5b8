#include "src/app/model_info.h"

#include <cmath>

#include <sys/stat.h>

#include <cstring>
#include <fstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/model_header.h"
#include "src/face/model_file.h"

namespace posetalk {
namespace {

std::string joinNames(const std::vector<std::string>& names, size_t max) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < max; ++i) s += (i ? ", " : "") + names[i];
  if (names.size() > max) s += fmt::format(", ... ({} more)", names.size() - max);
  return s;
}

std::string megabytes(uint64_t bytes) { return fmt::format("{:.1f} MB ({} bytes)", double(bytes) / 1e6, bytes); }

// A line "  key<padding>value".
void line(std::string& out, const char* key, const std::string& value) { out += fmt::format("  {:<12}{}\n", key, value); }

std::string describePtm(const std::string& path, uint64_t bytes) {
  const MorphableModel m = loadModel(path);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (int i = 0; i < m.vertexCount(); ++i) {
    lo = lo.cwiseMin(m.mean.segment<3>(3 * i));
    hi = hi.cwiseMax(m.mean.segment<3>(3 * i));
  }
  std::string out = path + "\n";
  line(out, "kind", "morphable face model");
  line(out, "version", fmt::format("{} (a .ptm file)", kModelFileVersion));
  line(out, "name", m.name);
  const char* command = m.name == "ict-facekit"           ? "posetalk model import --ict"
                        : m.name == "bfm-deep3dfacerecon" ? "posetalk model import --bfm"
                                                          : "";
  if (*command) line(out, "made by", command);
  line(out, "source", m.source);
  if (!m.sourceFiles.empty()) {
    line(out, "files", fmt::format("{} imported, SHA-256 (check with sha256sum -c):", m.sourceFiles.size()));
    for (const MorphableModel::SourceFile& f : m.sourceFiles) out += fmt::format("    {}  {}\n", f.sha256, f.name);
  }
  if (!m.unknownMaterials.empty()) {
    line(out, "materials", fmt::format("{} unknown to posetalk, rendered as skin in magenta: {}", m.unknownMaterials.size(),
                                       joinNames(m.unknownMaterials, 20)));
  }
  line(out, "vertices", std::to_string(m.vertexCount()));
  line(out, "triangles", std::to_string(m.triangleCount()));
  line(out, "size", fmt::format("{:.1f} x {:.1f} x {:.1f} mm (x, y, z); file {}", hi.x() - lo.x(), hi.y() - lo.y(),
                                hi.z() - lo.z(), megabytes(bytes)));
  line(out, "identity", fmt::format("{} modes: {}", m.identityCount(), joinNames(m.identityNames, 8)));
  line(out, "expression", fmt::format("{} modes: {}", m.expressionCount(), joinNames(m.expressionNames, 100)));
  line(out, "appearance",
       fmt::format("{}{}{}{}", m.uvs.empty() ? "no UVs" : "UVs", m.albedo.empty() ? "" : ", per-vertex albedo", m.gloss.empty() ? "" : ", a gloss map",
                   m.texture.empty() ? "" : fmt::format(", {}x{} texture", m.textureWidth, m.textureHeight)));
  int counts[kFaceMaterialCount] = {};
  for (FaceMaterial f : m.materials) ++counts[int(f)];
  std::string materials;
  for (int k = 0; k < kFaceMaterialCount; ++k) {
    if (counts[k]) materials += fmt::format("{}{} {}", materials.empty() ? "" : " ", faceMaterialName(FaceMaterial(k)), counts[k]);
  }
  line(out, "materials", materials + " (triangles)");
  std::string regions;
  for (const auto& [name, ids] : m.regions) regions += fmt::format("{}{} {}", regions.empty() ? "" : " ", name, ids.size());
  line(out, "regions", regions + " (vertices)");
  return out;
}

// A header's fields for display, whatever a damaged file holds there: the
// value when it has the expected type (a number within range), else the
// default -- never nlohmann's exception or an out-of-range conversion.
std::string textField(const json& o, const char* key, const char* otherwise) {
  const auto it = o.is_object() ? o.find(key) : o.end();
  return it != o.end() && it->is_string() ? it->get<std::string>() : otherwise;
}
double numberField(const json& o, const char* key) {
  const auto it = o.is_object() ? o.find(key) : o.end();
  return it != o.end() && it->is_number() ? it->get<double>() : 0.0;
}
long long countField(const json& o, const char* key) {
  const double v = numberField(o, key);
  return std::isfinite(v) && std::abs(v) < 1e15 ? static_cast<long long>(v) : 0;
}
bool flagField(const json& o, const char* key, bool otherwise) {
  const auto it = o.is_object() ? o.find(key) : o.end();
  return it != o.end() && it->is_boolean() ? it->get<bool>() : otherwise;
}
std::string dumped(const json& v) { return v.dump(-1, ' ', false, json::error_handler_t::replace); }

// "key value, key value" of a flat JSON object, in the file's order.
std::string flat(const json& j) {
  std::string s;
  for (auto it = j.begin(); it != j.end(); ++it) {
    s += fmt::format("{}{} {}", s.empty() ? "" : ", ", it.key(), it->is_string() ? it->get<std::string>() : dumped(*it));
  }
  return s;
}

std::string describeLearned(const std::string& path, const std::string& magic) {
  const bool pose = magic == kPoseModelMagic, face = magic == kFaceModelMagic, v2v = magic == kVid2VidModelMagic;
  const char* what = pose ? "pose model" : face ? "face model" : "vid2vid model";
  const ModelHeader h = readModelHeader(path, magic.c_str(), what);
  const json& j = h.config;
  const std::string kind = textField(j, "kind", "");
  const json config = j.is_object() && j.contains("config") && j["config"].is_object() ? j["config"] : json::object();
  std::string out = path + "\n";
  std::string summary, command;
  if (pose) {
    summary = kind == "cnn" ? "the CNN baseline (PoseGAN's generator without the GAN loss), head poses from speech"
                            : "PoseGAN, head poses from speech";
    command = kind == "cnn" ? "`posetalk train posegan --no-gan`" : "`posetalk train posegan` (or `posetalk finetune`)";
  } else if (face) {
    summary = kind == "fixed-identity" ? "the fixed-identity baseline, face expression from speech and pose"
                                       : "PGFace, face identity + expression from speech and pose";
    command = kind == "fixed-identity" ? "`posetalk train pgface --fixed-identity`"
                                       : "`posetalk train pgface` (or `posetalk finetune`)";
  } else {
    const bool temporal = flagField(config, "temporal", true);
    summary = temporal ? "renderings to video frames, with temporal smoothing"
                       : "renderings to video frames, each frame on its own";
    command = temporal ? "`posetalk train vid2vid`" : "`posetalk train vid2vid --per-frame`";
  }
  line(out, "kind", fmt::format("{}: {}", kind.empty() ? "unknown" : kind, summary));
  line(out, "version", fmt::format("{} (a {} file, {})", countField(j, "version"), magic, what));
  line(out, "made by", fmt::format("{}, {}", textField(j, "created_by", "an unknown posetalk"), command));
  line(out, "config", flat(config));
  if (j.contains("features") && j["features"].is_object()) {
    const json& f = j["features"];
    const size_t columns = f.contains("mean") && f["mean"].is_array() ? f["mean"].size() : 0;
    std::string rate;
    if (j.contains("fps") && j["fps"].is_array() && j["fps"].size() == 2) {
      const json& fps = j["fps"];
      rate = fps[1] == 1 ? fmt::format(" at {} fps", dumped(fps[0])) : fmt::format(" at {}/{} fps", dumped(fps[0]), dumped(fps[1]));
    }
    line(out, "hears", fmt::format("{}, {} columns{}", textField(f, "type", "unknown features"), columns, rate));
  }
  if (face) {
    line(out, "face", fmt::format("morphable model {}, lower face weighted x{}", textField(j, "morphable_model", "?"),
                                  numberField(j, "lower_face_weight")));
  }
  if (j.contains("speakers") && j["speakers"].is_array()) {
    std::vector<std::string> names;
    for (const json& s : j["speakers"]) names.push_back(textField(s, "name", "?"));
    line(out, "speakers", fmt::format("{}: {}", names.size(), joinNames(names, 20)));
    size_t filtered = 0, levelled = 0, blended = 0;
    for (const json& s : j["speakers"]) {
      filtered += s.is_object() && s.contains("postfilter");
      const bool object = s.is_object() && s.contains("postfilter") && s["postfilter"].is_object();
      levelled += object && s["postfilter"].contains("spread");
      blended += object && s["postfilter"].contains("mean_takes");
    }
    if (filtered > 0) {
      line(out, "postfilter", fmt::format("motion gains per band calibrated for {} of {} speakers{}{} (`model calibrate`)",
                                          filtered, names.size(),
                                          levelled == filtered ? ", each take's level brought towards the speaker's"
                                          : levelled > 0       ? fmt::format(", the take's level for {}", levelled)
                                                               : "",
                                          blended > 0 ? fmt::format(", the mean take blended in for {}", blended) : ""));
    }
  }
  if (j.contains("training") && j["training"].is_object()) {
    const json& t = j["training"];
    line(out, "training",
         fmt::format("{} epochs on dataset {}, best epoch {} (validation loss {:.4f})", countField(t, "epochs"),
                     textField(t, "dataset", "?"), countField(t, "best_epoch"), numberField(t, "validation_loss")));
  }
  if (v2v && j.contains("trained") && j["trained"].is_object()) {
    const json& t = j["trained"];
    line(out, "speakers", fmt::format("1: {}", textField(t, "speaker", "?")));
    line(out, "training", fmt::format("{} iterations on dataset {}, {}x{} frames", countField(t, "iterations"),
                                      textField(t, "dataset", "?"), countField(t, "width"), countField(t, "height")));
  }
  line(out, "size", fmt::format("{}: weights {} bytes, header {} bytes", megabytes(h.fileBytes),
                                h.fileBytes - h.weightsOffset, h.weightsOffset));
  return out;
}

}  // namespace

std::string describeModelFile(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) fail("{}: no such file", path);
  if (S_ISDIR(st.st_mode)) fail("{}: is a folder, expected a posetalk model file (.ptm, .pose, .face, .v2v)", path);
  requireRegularFile(path, "posetalk model file");
  char head[8] = {};
  {
    std::ifstream f(path, std::ios::binary);
    f.read(head, sizeof head);
  }
  try {
    if (std::memcmp(head, "PTMODEL\0", 8) == 0) return describePtm(path, uint64_t(st.st_size));
    const std::string magic = modelFileMagic(path);
    if (magic == kPoseModelMagic || magic == kFaceModelMagic || magic == kVid2VidModelMagic) {
      return describeLearned(path, magic);
    }
    if (!magic.empty()) fail("{}: a {} file, which this posetalk does not know (a newer version's?)", path, magic);
  } catch (const json::exception& e) {
    fail("{}: damaged model header ({})", path, e.what());
  }
  fail("{}: not a posetalk model file (.ptm from `posetalk model import`, or .pose, .face, .v2v from `posetalk train`)",
       path);
}

}  // namespace posetalk
