#include "renderer/scene.h"

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/json_reader.h"

namespace posetalk {
namespace {

using nlohmann::json;
using Reader = JsonReader;

// The default scene, documented key by key. Units: millimetres, degrees,
// linear RGB in [0, 1] (not sRGB).
const char* kDefaultScene = R"json({
  "camera": {
    "width": 512,              "//": "image size in pixels",
    "height": 512,
    "frame_height_mm": 390     , "//2": "height of the view at the head; or fov_deg, or focal_px"
  },
  "samples": 9,                "//3": "samples per pixel (stratified 3x3) where the image has an edge",
  "adaptive_contrast": 0.25,   "//3a": "edge: a luminance span above this (display-referred) over a pixel and its 4 neighbours in a 1-sample pass, or the silhouette; 0: samples everywhere",
  "interpolate_contrast": 0.1, "//3c": "that pass traces some pixels and fills each other from its 4 neighbours where no channel spans more than this; 0: traces every pixel",
  "interpolate_levels": 2,     "//3d": "1: it traces a checkerboard first; 2: one pixel in each 2x2, then the centres and edges between",
  "seed": 0,
  "animated_seed": true,       "//3b": "false: the same sample pattern every frame (no noise that moves)",
  "background": [0.06, 0.07, 0.09],
  "head": { "distance_mm": 650, "model": "builtin" },
  "lights": {
    "sh": [0.55, 0.05, 0.12, 0.0, 0.0, 0.0, -0.02, 0.0, 0.0,
           0.52, 0.05, 0.12, 0.0, 0.0, 0.0, -0.02, 0.0, 0.0,
           0.50, 0.05, 0.12, 0.0, 0.0, 0.0, -0.02, 0.0, 0.0],
    "directional": [
      { "direction": [0.45, 0.5, 1.0], "color": [1.25, 1.18, 1.08], "shadows": true, "angle_deg": 3 },
      { "direction": [-0.8, 0.1, 0.5], "color": [0.18, 0.2, 0.25], "shadows": false }
    ],
    "ambient_occlusion": { "samples": 0, "distance_mm": 60 }
  },
  "backdrop": { "enabled": false, "distance_mm": 1100, "color": [0.3, 0.32, 0.35] },
  "shoulders": { "enabled": true, "color": [0.1, 0.14, 0.2] }
})json";

void applyOverride(json& root, const std::string& file, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) failUsage("-D {}: expected key=value, e.g. -D camera.width=256", assignment);
  const std::string path = assignment.substr(0, eq), text = assignment.substr(eq + 1);
  json value;
  try {
    value = json::parse(text);
  } catch (const json::exception&) {
    value = text;  // a bare word is a string
  }
  if (!root.is_object()) fail("{}: not a scene (expected a JSON object of settings)", file);
  json* at = &root;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) failUsage("-D {}: empty key", assignment);
    if (dot == std::string::npos) {
      (*at)[part] = value;
      return;
    }
    if (!at->contains(part) || !(*at)[part].is_object()) {
      failUsage("-D {}: {} has no {} (see the keys of {})", assignment, file, path.substr(0, dot), file);
    }
    at = &(*at)[part];
    start = dot + 1;
  }
}

// An image file as linear RGB (sRGB files are decoded; EXR/HDR are linear).
std::vector<float> readImageLinear(const std::string& file, const std::string& key, const std::string& path,
                                   int& width, int& height) {
  requireRegularFile(path, "image file", file + ": " + key);
  auto in = OIIO::ImageInput::open(path);
  if (!in) fail("{}: {}: cannot read image {} ({})", file, key, path, OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  width = spec.width;
  height = spec.height;
  const int nch = spec.nchannels;
  std::vector<float> px(size_t(width) * size_t(height) * size_t(nch));
  if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, px.data())) {
    fail("{}: {}: cannot read the pixels of {} ({})", file, key, path, in->geterror());
  }
  const bool linear = spec.format.is_floating_point();
  std::vector<float> rgb(size_t(width) * size_t(height) * 3);
  for (size_t i = 0; i < size_t(width) * size_t(height); ++i) {
    for (int c = 0; c < 3; ++c) {
      const float v = px[i * size_t(nch) + size_t(nch >= 3 ? c : 0)];
      rgb[i * 3 + size_t(c)] = linear ? v : srgbToLinear(v);
    }
  }
  return rgb;
}

std::string relativeTo(const std::string& scenePath, const std::string& p) {
  if (scenePath.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(scenePath).parent_path() / p).string();
}

// Shoulders: a flattened ellipsoid under the neck, in camera space, lit and
// shadowed like the head (static: they do not follow the head's pose).
StaticMesh makeShoulders(float headDistance, const Eigen::Vector3f& albedo) {
  StaticMesh m;
  m.albedo = albedo;
  const int rings = 24, segments = 48;
  // Camera frame: y down; the top of the shoulders is 160 mm below the head's origin.
  const Eigen::Vector3f centre(0, 245, headDistance + 25);
  const Eigen::Vector3f radii(205, 85, 115);
  for (int i = 0; i <= rings; ++i) {
    const float th = float(M_PI) * float(i) / rings;
    for (int j = 0; j < segments; ++j) {
      const float ph = 2 * float(M_PI) * float(j) / segments;
      m.positions.insert(m.positions.end(), {centre.x() + radii.x() * std::sin(th) * std::cos(ph),
                                             centre.y() - radii.y() * std::cos(th),
                                             centre.z() + radii.z() * std::sin(th) * std::sin(ph)});
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const uint32_t a = uint32_t(i * segments + j), b = uint32_t(i * segments + (j + 1) % segments);
      m.triangles.insert(m.triangles.end(), {a, b, a + uint32_t(segments), b, b + uint32_t(segments), a + uint32_t(segments)});
    }
  }
  return m;
}

}  // namespace

const char* defaultSceneJson() { return kDefaultScene; }

Scene loadScene(const std::string& path, const std::vector<std::string>& overrides) {
  Scene scene;
  const std::string file = path.empty() ? "(default scene)" : path;
  scene.path = path;
  json root;
  if (path.empty()) {
    root = json::parse(kDefaultScene);
  } else {
    requireRegularFile(path, "scene file");
    root = parseJsonFile(path);
  }
  for (const std::string& o : overrides) applyOverride(root, file, o);

  Reader top(file, root);
  RenderSettings& r = scene.render;
  if (top.has("head")) {
    Reader head = top.object("head");
    if (head.has("distance_mm")) scene.headDistance = float(head.number("distance_mm", 100, 10000));
    if (head.has("model")) {
      scene.model = head.string("model");
      if (scene.model != "builtin" && !path.empty() && std::filesystem::path(scene.model).is_relative()) {
        scene.model = (std::filesystem::path(path).parent_path() / scene.model).string();
      }
    }
  }
  {
    // camera.width, camera.height: pixels. camera.fov_deg: vertical field of
    // view; or camera.frame_height_mm: the height the view spans at the
    // head's distance (the "framing"); one of the two, default 330 mm.
    // Or camera.focal_px: the focal length in pixels (as a calibrated camera gives it).
    // camera.orbit_deg: [yaw, pitch], the view round the person (scene.h):
    // scenes/three-quarter.json is the default scene at [35, 0].
    Reader cam = top.object("camera");
    const int w = cam.integer("width", 16, 8192), h = cam.integer("height", 16, 8192);
    float fov = 0;
    if (cam.has("focal_px")) {
      if (cam.has("fov_deg") || cam.has("frame_height_mm")) fail("{}: camera: give one of focal_px, fov_deg, frame_height_mm", file);
      fov = float(2.0 * std::atan(0.5 * h / cam.number("focal_px", 1, 1e6)) * 180.0 / M_PI);
    } else if (cam.has("fov_deg")) {
      fov = float(cam.number("fov_deg", 1, 150));
      if (cam.has("frame_height_mm")) fail("{}: camera: give fov_deg or frame_height_mm, not both", file);
    } else {
      const double frame = cam.has("frame_height_mm") ? cam.number("frame_height_mm", 10, 100000) : 330.0;
      fov = float(2.0 * std::atan(0.5 * frame / scene.headDistance) * 180.0 / M_PI);
    }
    r.camera = PinholeCamera::fromFieldOfView(w, h, fov);
    if (cam.has("orbit_deg")) {
      const std::vector<float> orbit = cam.numbers("orbit_deg", 2);
      if (!(std::abs(orbit[0]) <= 90) || !(std::abs(orbit[1]) <= 60)) {
        fail("{}: camera.orbit_deg: expected [yaw, pitch] within 90 and 60 degrees, got [{}, {}]", file, orbit[0], orbit[1]);
      }
      const float deg = float(M_PI / 180);
      const Eigen::Vector3f pivot(0, 0, scene.headDistance);
      scene.view = Eigen::Translation3f(pivot) *
                   (Eigen::AngleAxisf(orbit[1] * deg, Eigen::Vector3f::UnitX()) *
                    Eigen::AngleAxisf(orbit[0] * deg, Eigen::Vector3f::UnitY())) *
                   Eigen::Translation3f(-pivot);
    }
  }
  if (top.has("samples")) r.samplesPerPixel = top.integer("samples", 1, 4096);  // per pixel
  if (top.has("adaptive_contrast")) r.adaptiveContrast = float(top.number("adaptive_contrast", 0, 1));
  if (top.has("interpolate_contrast")) r.interpolateContrast = float(top.number("interpolate_contrast", 0, 1));
  if (top.has("interpolate_levels")) r.interpolateLevels = top.integer("interpolate_levels", 1, 2);
  if (top.has("seed")) r.seed = uint64_t(top.integer("seed", 0, 2147483647));
  if (top.has("animated_seed")) r.animatedSeed = top.boolean("animated_seed");
  // background: a linear RGB colour [r, g, b], or an image file (stretched to the frame).
  if (top.has("background")) {
    if (root["background"].is_string()) {
      r.backgroundImage = readImageLinear(file, "background", relativeTo(path, top.string("background")),
                                          r.backgroundWidth, r.backgroundHeight);
    } else {
      r.background = top.vec3("background");
    }
  }
  // material: {texture: an image replacing the model's skin texture (needs UVs)}
  if (top.has("material")) {
    Reader mat = top.object("material");
    if (mat.has("texture")) {
      scene.texture = readImageLinear(file, "material.texture", relativeTo(path, mat.string("texture")),
                                      scene.textureWidth, scene.textureHeight);
    }
  }
  // shoulders: {enabled, color}: a static torso under the neck.
  if (top.has("shoulders")) {
    Reader sh = top.object("shoulders");
    const bool enabled = sh.has("enabled") ? sh.boolean("enabled") : true;
    const Eigen::Vector3f color = sh.has("color") ? sh.vec3("color") : Eigen::Vector3f(0.12f, 0.16f, 0.22f);
    if (enabled) {
      scene.shoulders = makeShoulders(scene.headDistance, color);
      for (size_t i = 0; !scene.view.matrix().isIdentity(0) && i + 2 < scene.shoulders->positions.size(); i += 3) {
        Eigen::Map<Eigen::Vector3f> v(&scene.shoulders->positions[i]);
        v = scene.view * Eigen::Vector3f(v);
      }
    }
  }
  if (top.has("lights")) {
    Reader lights = top.object("lights");
    // lights.sh: 27 spherical-harmonics coefficients (r0..r8, g0..g8, b0..b8),
    // Deep3DFaceRecon's convention after its +0.8 on each channel's first.
    if (lights.has("sh")) {
      auto sh = lights.numbers("sh", 27);
      std::copy(sh.begin(), sh.end(), r.sh.begin());
    }
    // lights.directional: [{direction: [x,y,z] camera space, the way light
    // travels; color: [r,g,b]; shadows: bool; angle_deg: soft-shadow radius}]
    if (lights.has("directional")) {
      const json& list = lights.raw("directional");
      if (!list.is_array()) fail("{}: lights.directional: expected an array of lights", file);
      for (size_t i = 0; i < list.size(); ++i) {
        Reader l(file, list[i], "lights.directional[" + std::to_string(i) + "]");
        DirectionalLight d;
        d.direction = l.vec3("direction");
        if (d.direction.norm() < 1e-6f) fail("{}: {}: the direction is zero", file, l.key("direction"));
        d.direction.normalize();
        if (l.has("color")) d.color = l.vec3("color");
        if (l.has("shadows")) d.shadows = l.boolean("shadows");
        if (l.has("angle_deg")) d.angularRadiusDegrees = float(l.number("angle_deg", 0, 45));
        r.lights.push_back(d);
      }
    }
    // lights.ambient_occlusion: {samples: rays per sample (0 = off), distance_mm}
    if (lights.has("ambient_occlusion")) {
      Reader ao = lights.object("ambient_occlusion");
      if (ao.has("samples")) r.aoSamples = ao.integer("samples", 0, 256);
      if (ao.has("distance_mm")) r.aoDistance = float(ao.number("distance_mm", 0.1, 10000));
    }
  }
  // backdrop: {enabled, distance_mm, color}: a wall behind the head that
  // catches its shadow.
  if (top.has("backdrop")) {
    Reader b = top.object("backdrop");
    const bool enabled = b.has("enabled") ? b.boolean("enabled") : true;
    const float z = b.has("distance_mm") ? float(b.number("distance_mm", 10, 100000)) : 1100.0f;
    const Eigen::Vector3f color = b.has("color") ? b.vec3("color") : Eigen::Vector3f(0.3f, 0.3f, 0.3f);
    if (enabled) {
      if (z <= scene.headDistance) fail("{}: backdrop.distance_mm: {} is not behind the head ({} mm)", file, z, scene.headDistance);
      StaticMesh wall;
      const float half = 2.0f * z;  // wider than any view
      wall.positions = {-half, -half, z, half, -half, z, half, half, z, -half, half, z};
      wall.triangles = {0, 2, 1, 0, 3, 2};
      wall.albedo = color;
      scene.backdrop = wall;
    }
  }
  return scene;
}

}  // namespace posetalk
