// The fuzz targets' committed corpora (fuzz/corpus/<format>/: the seeds, and
// the inputs that once crashed a reader, ran it out of memory or let a
// library's exception out -- regression-*) replayed through the normal
// build: each file must give a posetalk error or a result, nothing else.
// scripts/fuzz.sh mutates from the same corpora under the sanitizers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "fuzz/fuzz_targets.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

void replay(const std::string& format, void (*target)(const uint8_t*, size_t)) {
  const fs::path dir = fs::path(POSETALK_SOURCE_DIR) / "fuzz" / "corpus" / format;
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  int files = 0, regressions = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    SCOPED_TRACE(e.path().string());
    EXPECT_NO_THROW(target(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    ++files;
    regressions += e.path().filename().string().rfind("regression-", 0) == 0;
  }
  EXPECT_GT(files - regressions, 0) << "no seeds in " << dir;
}

TEST(FuzzCorpus, Npy) { replay("npy", fuzz::npy); }
TEST(FuzzCorpus, PoseCsv) { replay("pose_csv", fuzz::poseCsv); }
TEST(FuzzCorpus, Ptm) { replay("ptm", fuzz::ptm); }
TEST(FuzzCorpus, ModelHeader) { replay("model_header", fuzz::modelHeader); }
TEST(FuzzCorpus, Deep3dMat) { replay("deep3d_mat", fuzz::deep3dMat); }
TEST(FuzzCorpus, Scene) { replay("scene", fuzz::scene); }
TEST(FuzzCorpus, Gltf) { replay("gltf", fuzz::gltf); }

// The glTF seeds are avatars the importer takes (a seed it refused would
// start the fuzzer from an early error, far from the geometry, skinning and
// texture code): each imports, with the modes its names or its blendshape
// map give, and what fuzz/make_seeds.cpp put in it.
TEST(FuzzCorpus, GltfSeedsImport) {
  const fs::path dir = fs::path(POSETALK_SOURCE_DIR) / "fuzz" / "corpus" / "gltf";
  auto import = [&](const std::string& name) {
    std::ifstream in(dir / name, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_FALSE(bytes.empty()) << dir / name;
    return fuzz::importGltfInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  };
  using Names = std::vector<std::string>;

  const MorphableModel textured = import("textured.glb");
  EXPECT_EQ(textured.expressionNames, (Names{"jawOpen", "mouthClose", "eyeBlink_L"}));
  EXPECT_EQ(textured.vertexCount(), 9);
  EXPECT_EQ(textured.triangleCount(), 8);
  ASSERT_EQ(textured.textureWidth, 2);
  ASSERT_EQ(textured.textureHeight, 2);
  EXPECT_EQ(textured.texture[0], 200) << "the PNG's first pixel";

  // The teeth's jawOpen is the face's JawOpen: one mode.
  const MorphableModel colours = import("colours.gltf");
  EXPECT_EQ(colours.expressionNames, (Names{"jawOpen", "mouthFunnel", "eyeBlink_R"}));
  EXPECT_EQ(colours.vertexCount(), 9 + 4);
  EXPECT_EQ(colours.triangleCount(), 8 + 2) << "a strip of 4 is 2 triangles";
  EXPECT_TRUE(colours.texture.empty());
  EXPECT_FALSE(colours.regions.at("mouth_interior").empty()) << "the teeth";

  // MouthOpen renamed, Blink_L split in two weighted modes, LipsTogether left out.
  const MorphableModel mapped = import("map.txt");
  EXPECT_EQ(mapped.expressionNames, (Names{"jawOpen", "eyeBlink_L", "eyeSquint_L"}));

  // Shorts in millimetres scaled to metres by the joints, then to posetalk's
  // millimetres: the values the file holds; the node's own translation ignored.
  const MorphableModel skinned = import("skinned-quantized.glb");
  EXPECT_EQ(skinned.expressionNames, (Names{"jawOpen", "mouthClose"}));
  ASSERT_EQ(skinned.vertexCount(), 5);
  EXPECT_EQ(skinned.triangleCount(), 3) << "a fan of 5";
  const std::vector<float> fan = {0, 0, 50, -30, 30, 50, -30, -30, 50, 30, -30, 50, 30, 30, 50};
  for (size_t i = 0; i < fan.size(); ++i) EXPECT_NEAR(skinned.mean[Eigen::Index(i)], fan[i], 1e-3) << i;
  EXPECT_NEAR(skinned.expressionBasis(3 * 2 + 1, 0), -12.0, 1e-3) << "the sparse jaw target at a lower corner";
}

}  // namespace
}  // namespace posetalk
