// What a newcomer trips over (issue 19), through the posetalk binary as users
// run it: predict, eval and finetune default to the shipped models and speaker
// ada as synth does; `model info` describes every posetalk file; an imported
// model records names and checksums, not this machine's paths; outputs make
// their missing parent folders; a predict folder holds one take; and
// scripts/evaluate-default-models.sh makes what it needs and says what it does.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>

#include "src/core/npy.h"
#include "src/core/sha256.h"
#include "tests/test_support.h"

#ifndef POSETALK_SOURCE_DIR
#error "POSETALK_SOURCE_DIR must name the source tree"
#endif

namespace posetalk {
namespace {

namespace fs = std::filesystem;
using test::quote;
using test::ScratchDir;

const std::string kModels = POSETALK_SOURCE_DIR "/models";

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// One line on stderr naming `culprit`, a nonzero exit.
void expectOneLineError(const test::CommandResult& r, const std::string& culprit, const std::string& what) {
  EXPECT_NE(r.exitCode, 0) << what;
  const std::vector<std::string> lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << what << "\nstderr:\n" << r.err;
  EXPECT_TRUE(contains(lines[0], "error")) << lines[0];
  EXPECT_TRUE(contains(lines[0], culprit)) << what << ": " << lines[0];
}

// A small dataset of synthetic speakers: 3 clips of 10 s each (one each for
// training, validation and test), the shipped models' features.
std::string tinyDataset(const ScratchDir& dir, const std::string& speakers) {
  const std::string path = dir / "speakers";
  const auto r = test::posetalk("-q dataset synth -o " + quote(path) + " " + speakers + " --minutes 0.5 --clip-seconds 10");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return path;
}

// --- defaults: the shipped models and speaker ada, as synth ---------------------------

TEST(Defaults, PredictUsesTheShippedModelsAndSpeakerAda) {
  ScratchDir dir;
  const std::string text = " --text 'Hello there, how are you?' ";
  auto r = test::posetalk("predict" + text + "-o " + quote(dir / "default"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "speaker ada")) << r.err;
  // The same take as naming the shipped files and the speaker.
  r = test::posetalk("-q predict" + text + "--pose-model " + quote(kModels + "/posegan-ada.pose") + " --face-model " +
                     quote(kModels + "/pgface.face") + " --speaker ada -o " + quote(dir / "named"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"poses.csv", "coeffs.npy"}) {
    ASSERT_TRUE(fs::exists(dir / "default/" + f)) << f;
    EXPECT_TRUE(test::readFile(dir / "default/" + f) == test::readFile(dir / "named/" + f)) << f;
  }
  const NpyArray coeffs = readNpy(dir / "default/coeffs.npy");
  ASSERT_EQ(coeffs.shape.size(), 2u);
  EXPECT_EQ(coeffs.shape[1], 70u);  // the built-in head: 42 identity + 28 expression
  // Another shipped speaker moves differently; --pose-model cnn is the shipped baseline.
  ASSERT_EQ(test::posetalk("-q predict" + text + "--speaker dana -o " + quote(dir / "dana")).exitCode, 0);
  EXPECT_FALSE(test::readFile(dir / "dana/poses.csv") == test::readFile(dir / "default/poses.csv"));
  r = test::posetalk("predict" + text + "--pose-model cnn -o " + quote(dir / "cnn"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "cnn.pose")) << r.err;
  // Without --audio or --text: the bundled sample speech, as synth.
  ASSERT_EQ(test::posetalk("-q predict --face-model none -o " + quote(dir / "sample")).exitCode, 0);
  EXPECT_GT(test::readFile(dir / "sample/poses.csv").size(), 1000u);
}

TEST(Defaults, ASpeakerWithoutAShippedModelIsNamed) {
  ScratchDir dir;
  const auto r = test::posetalk("predict --text 'Hello.' --speaker fay -o " + quote(dir / "take"));
  expectOneLineError(r, "--speaker fay: no shipped PoseGAN", "predict --speaker fay");
  EXPECT_TRUE(contains(r.err, "ada, boris, chen, dana, emil")) << r.err;
  EXPECT_FALSE(fs::exists(dir / "take"));
}

TEST(Defaults, HelpStatesTheDefaults) {
  const auto predict = test::posetalk("predict --help");
  ASSERT_EQ(predict.exitCode, 0);
  for (const char* s : {"models/posegan-<speaker>.pose", "models/pgface.face", "models/cnn.pose", "none", "=ada", "sample speech"}) {
    EXPECT_TRUE(contains(predict.out, s)) << "predict --help lacks " << s << ":\n" << predict.out;
  }
  const auto finetune = test::posetalk("finetune --help");
  for (const char* s : {"models/posegan-pretrained.pose", "models/pgface.face"}) {
    EXPECT_TRUE(contains(finetune.out, s)) << "finetune --help lacks " << s << ":\n" << finetune.out;
  }
  const auto eval = test::posetalk("eval --help");
  for (const char* s : {"models/posegan-{speaker}.pose", "models/cnn.pose", "models/pgface.face", "models/pgface-fixed-identity.face", "none"}) {
    EXPECT_TRUE(contains(eval.out, s)) << "eval --help lacks " << s << ":\n" << eval.out;
  }
}

// Every default goes through the shipped-models folder: with an empty one,
// each command names the option whose shipped model is missing.
TEST(Defaults, EveryDefaultIsAShippedModel) {
  ScratchDir dir, empty;
  const std::string data = tinyDataset(dir, "--speakers 1");
  const std::string env = "POSETALK_MODELS=" + quote(empty.path()) + " ";
  struct Case {
    std::string args, culprit;
  };
  for (const Case& c : std::vector<Case>{
           {"predict --text Hello -o " + quote(dir / "t"), "--speaker: the shipped model " + empty.path() + "/posegan-ada.pose is missing"},
           {"predict --text Hello --pose-model cnn -o " + quote(dir / "t"), "--pose-model: the shipped model " + empty.path() + "/cnn.pose"},
           {"predict --text Hello --pose-model " + quote(kModels + "/posegan-ada.pose") + " -o " + quote(dir / "t"),
            "--face-model: the shipped model " + empty.path() + "/pgface.face"},
           {"finetune --data " + quote(data) + " --speaker ada -o " + quote(dir / "t"), "--pose-init: the shipped model " + empty.path() + "/posegan-pretrained.pose"},
           {"finetune --data " + quote(data) + " --speaker ada --pose-init " + quote(kModels + "/posegan-pretrained.pose") + " -o " + quote(dir / "t"),
            "--face-init: the shipped model " + empty.path() + "/pgface.face"},
           {"eval --data " + quote(data), "--posegan"},
           {"eval --data " + quote(data) + " --posegan none", "--cnn: the shipped model " + empty.path() + "/cnn.pose"},
           {"eval --data " + quote(data) + " --posegan none --cnn none", "--pgface: the shipped model " + empty.path() + "/pgface.face"},
           {"eval --data " + quote(data) + " --posegan none --cnn none --pgface none",
            "--fixed-identity: the shipped model " + empty.path() + "/pgface-fixed-identity.face"},
       }) {
    const auto r = test::run(env + quote(POSETALK_BIN) + " " + c.args);
    expectOneLineError(r, c.culprit, c.args);
    EXPECT_FALSE(fs::exists(dir / "t")) << c.args;
  }
}

TEST(Defaults, EvalScoresTheShippedModels) {
  ScratchDir dir;
  const std::string data = tinyDataset(dir, "--speakers 1");  // ada
  const auto r = test::posetalk("-q eval --data " + quote(data) + " --classifier-epochs 0 --no-table1");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* row : {"| PoseGAN |", "| CNN |", "| PGFace |", "| Fixed identity |"}) {
    EXPECT_TRUE(contains(r.out, row)) << row << " missing:\n" << r.out;
  }
  // `none` leaves a model out.
  const auto without = test::posetalk("-q eval --data " + quote(data) + " --classifier-epochs 0 --no-table1 --cnn none --fixed-identity none");
  ASSERT_EQ(without.exitCode, 0) << without.err;
  EXPECT_FALSE(contains(without.out, "| CNN |")) << without.out;
  EXPECT_FALSE(contains(without.out, "| Fixed identity |")) << without.out;
  // A speaker without a shipped PoseGAN is named before any work; the shipped
  // CNN and PGFace, which do not know her, are left out, and said so.
  ASSERT_EQ(test::posetalk("-q dataset synth --into " + quote(data) + " --style fay --minutes 0.5 --clip-seconds 10").exitCode, 0);
  expectOneLineError(test::posetalk("eval --data " + quote(data) + " --classifier-epochs 0"), "speaker fay: no shipped PoseGAN",
                     "eval with fay");
  const auto fay = test::posetalk("eval --data " + quote(data) + " --speaker fay --posegan none --classifier-epochs 0 --no-table1");
  ASSERT_EQ(fay.exitCode, 0) << fay.err;
  EXPECT_TRUE(contains(fay.err, "no CNN rows: the shipped " + kModels + "/cnn.pose does not know speaker fay (give --cnn FILE)")) << fay.err;
  EXPECT_TRUE(contains(fay.err, "no PGFace rows")) << fay.err;
  EXPECT_FALSE(contains(fay.out, "| CNN |")) << fay.out;
}

// The cells of the row of `table` (eval --out's CSV) whose first cells are `key`.
std::vector<double> csvRow(const std::string& table, const std::string& key) {
  std::ifstream f(table);
  for (std::string line; std::getline(f, line);) {
    if (line.rfind(key + ",", 0) != 0) continue;
    std::vector<double> cells;
    std::stringstream ss(line.substr(key.size() + 1));
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell.empty() ? -1 : std::atof(cell.c_str()));
    return cells;
  }
  ADD_FAILURE() << table << " has no row " << key;
  return {};
}

// The shipped models against the baselines on a small test split of the five
// speakers they know (issue 20's shipped-model regression test): a PoseGAN
// that stops moving (it output its initial pose, or averaged like the CNN:
// amplitude 0.34 of yaw, `--posegan models/cnn.pose`) or shakes, or whose
// motion is further from the real than the CNN's, fails here.
TEST(Defaults, TheShippedModelsBeatTheBaselines) {
  ScratchDir dir;
  const std::string data = dir / "speakers";
  // Three test windows a speaker: with one (--minutes 1.2) real motion from
  // elsewhere in the same clips (Random) scored 0.45 of the test split's yaw.
  ASSERT_EQ(test::posetalk("-q dataset synth -o " + quote(data) + " --speakers 5 --minutes 3 --clip-seconds 12").exitCode, 0);
  const auto r = test::posetalk("-q eval --data " + quote(data) + " --no-table1 --out " + quote(dir / "eval"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string t2 = dir / "eval/table2.csv", t4 = dir / "eval/table4.csv", t5 = dir / "eval/table5.csv";
  // Table 5, pooled: amplitude per axis and velocity near the real motion's, Fréchet below the CNN's.
  const std::vector<double> gan = csvRow(t5, "PoseGAN,all"), cnn = csvRow(t5, "CNN,all");
  ASSERT_GE(gan.size(), 5u);
  ASSERT_GE(cnn.size(), 5u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_GT(gan[k], 0.7) << "amplitude of axis " << k;
    EXPECT_LT(gan[k], 1.5) << "amplitude of axis " << k;
  }
  EXPECT_GT(gan[3], 0.7) << "velocity";
  EXPECT_LT(gan[3], 1.4) << "velocity";
  EXPECT_LT(gan[4], cnn[4]) << "Fréchet motion distance";
  // Table 2: nearer the truth than real motion from elsewhere (Random) and than the mean pose.
  const std::vector<double> ganPose = csvRow(t2, "PoseGAN"), mean = csvRow(t2, "Mean"), random = csvRow(t2, "Random");
  ASSERT_GE(ganPose.size(), 2u);
  EXPECT_LT(ganPose[0], mean[0]) << "L_pose";
  // Per pose dimension: a generator starts at the true pose, so its L_pose is their mean.
  ASSERT_EQ(ganPose.size(), 9u);
  double dimensions = 0;
  for (size_t d = 3; d < 9; ++d) dimensions += ganPose[d] / 6;
  EXPECT_NEAR(dimensions, ganPose[0], 1e-4 * ganPose[0]);
  EXPECT_LT(ganPose[0], random[0]) << "L_pose";
  EXPECT_LT(ganPose[1], random[1]) << "L_p-motion";
  // Table 4: the judge names PoseGAN's speakers far more often than chance (Mean's 0.2).
  const std::vector<double> judged = csvRow(t4, "PoseGAN"), meanJudged = csvRow(t4, "Mean");
  ASSERT_FALSE(judged.empty());
  EXPECT_GT(judged[0], meanJudged[0] + 0.3) << "true-speaker confidence";
  // Table 3: PGFace's face nearer the truth than the shipped baseline that keeps the identity fixed
  // (PGFace's identity guessed from speech is worth a few per cent).
  const std::vector<double> face = csvRow(dir / "eval/table3.csv", "PGFace"), fixed = csvRow(dir / "eval/table3.csv", "Fixed identity");
  ASSERT_GE(face.size(), 1u);
  ASSERT_GE(fixed.size(), 1u);
  EXPECT_LT(face[0], fixed[0]) << "L_shape";
  // PGFace's jaw is in sync with the speech.
  std::ifstream md(dir / "eval/eval.md");
  const std::string report((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(contains(report, "Audio-visual offset (PGFace's jaw opening vs speech energy): 0 frames")) << report;
}

TEST(Defaults, FinetuneStartsFromTheShippedPretrainedModels) {
  ScratchDir dir;
  const std::string data = tinyDataset(dir, "--speakers 0 --style fay");
  const std::string common = "-q --threads 1 finetune --data " + quote(data) + " --speaker fay --epochs 1";
  auto r = test::posetalk(common + " -o " + quote(dir / "default/fay"));  // the parent folder is made too
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::posetalk(common + " --pose-init " + quote(kModels + "/posegan-pretrained.pose") + " --face-init " +
                     quote(kModels + "/pgface.face") + " -o " + quote(dir / "named"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* f : {"posegan-fay.pose", "pgface-fay.face"}) {
    ASSERT_TRUE(fs::exists(dir / "default/fay/" + f)) << f;
    EXPECT_TRUE(test::readFile(dir / "default/fay/" + f) == test::readFile(dir / "named/" + f)) << f;
  }
  // And the result is a model of fay's, described by model info.
  r = test::posetalk("model info " + quote(dir / "default/fay/posegan-fay.pose"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "speakers    1: fay")) << r.out;
  EXPECT_TRUE(contains(r.out, "noise_dims 4, width 32, window 256")) << r.out;  // the pretrained network's shape
}

// --- model info: every posetalk file ----------------------------------------------------

TEST(ModelInfo, DescribesTheShippedModels) {
  struct Case {
    std::string file;
    std::vector<std::string> lines;
  };
  for (const Case& c : std::vector<Case>{
           {"posegan-ada.pose",
            {"  kind        posegan: PoseGAN", "  version     5 (a POSETALK-POSE-MODEL file", "`posetalk train posegan`",
             "  made by     posetalk ", "  config      adversarial true, feature_dims 44, noise_dims 4", "  hears       posetalk-phonetic-v1, 44 columns at 30 fps",
             "  speakers    1: ada\n", "  postfilter  motion gains per band calibrated for 1 of 1 speakers, each take's level brought towards the speaker's, the mean take blended in for 1",
             "  training    20 epochs on dataset speakers, best epoch", "  size        1.9 MB ("}},
           {"cnn.pose", {"  kind        cnn: the CNN baseline", "`posetalk train posegan --no-gan`", "  speakers    5: ada, boris, chen, dana, emil\n"}},
           {"pgface.face",
            {"  kind        pgface: PGFace", "`posetalk train pgface`", "identity_dims 42", "  face        morphable model builtin, lower face weighted x10",
             "  speakers    5: ada, boris, chen, dana, emil\n", "  training    20 epochs on dataset speakers"}},
           {"pgface-fixed-identity.face",
            {"  kind        fixed-identity: the fixed-identity baseline", "`posetalk train pgface --fixed-identity`",
             "fixed_identity true", "  speakers    5: ada, boris, chen, dana, emil\n", "  training    20 epochs on dataset speakers"}},
           {"vid2vid-ada.v2v",
            {"  kind        vid2vid: renderings to video frames, with temporal smoothing", "`posetalk train vid2vid`",
             "  config      downsampling 2, residual_blocks 6, temporal true, width 16", "  speakers    1: ada\n",
             "  training    1200 iterations on dataset ada, 256x256 frames"}},
       }) {
    const auto r = test::posetalk("model info " + quote(kModels + "/" + c.file));
    ASSERT_EQ(r.exitCode, 0) << c.file << ": " << r.err;
    EXPECT_EQ(r.out.rfind(kModels + "/" + c.file + "\n", 0), 0u) << r.out;
    for (const std::string& l : c.lines) EXPECT_TRUE(contains(r.out, l)) << c.file << " lacks \"" << l << "\":\n" << r.out;
  }
}

TEST(ModelInfo, DescribesModelsTrainedHere) {
  ScratchDir dir;
  const std::string data = tinyDataset(dir, "--speakers 2");
  ASSERT_EQ(test::posetalk("-q train posegan --no-gan --data " + quote(data) + " -o " + quote(dir / "m/c.pose") +
                           " --epochs 1 --width 8 --window 64 --max-windows 4").exitCode, 0);
  ASSERT_EQ(test::posetalk("-q train pgface --fixed-identity --data " + quote(data) + " -o " + quote(dir / "m/f.face") +
                           " --epochs 1 --width 8 --max-samples 32").exitCode, 0);
  auto r = test::posetalk("model info " + quote(dir / "m/c.pose"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* l : {"  kind        cnn:", "adversarial false", "width 8, window 64", "  speakers    2: ada, boris\n",
                        "  training    1 epochs on dataset speakers"}) {
    EXPECT_TRUE(contains(r.out, l)) << l << ":\n" << r.out;
  }
  r = test::posetalk("model info " + quote(dir / "m/f.face"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* l : {"  kind        fixed-identity: the fixed-identity baseline", "`posetalk train pgface --fixed-identity`",
                        "fixed_identity true", "  speakers    2: ada, boris\n"}) {
    EXPECT_TRUE(contains(r.out, l)) << l << ":\n" << r.out;
  }
}

TEST(ModelInfo, AnythingElseIsOneLine) {
  ScratchDir dir;
  std::ofstream(dir / "notes.pose") << "These are notes.\n";
  std::ofstream(dir / "empty.face").close();
  std::ofstream(dir / "headless.pose") << "POSETALK-POSE-MODEL\n";
  std::ofstream(dir / "badjson.face") << "POSETALK-FACE-MODEL\n{\"kind\": \n";
  std::ofstream(dir / "future.pose") << "POSETALK-GAZE-MODEL\n{}\n";
  test::writeSolidPng(dir / "image.png", 8, 8, 1, 2, 3);
  fs::rename(dir / "image.png", dir / "image.ptm");
  struct Case {
    std::string file, culprit;
  };
  for (const Case& c : std::vector<Case>{{dir / "notes.pose", "notes.pose: not a posetalk model file"},
                                         {dir / "empty.face", "empty.face: not a posetalk model file"},
                                         {dir / "image.ptm", "image.ptm: not a posetalk model file"},
                                         {dir / "headless.pose", "headless.pose: truncated pose model (no configuration)"},
                                         {dir / "badjson.face", "badjson.face: damaged face model"},
                                         {dir / "future.pose", "future.pose: a POSETALK-GAZE-MODEL file"},
                                         {dir / "none.pose", "none.pose: no such file"},
                                         {dir.path(), "is a folder"}}) {
    expectOneLineError(test::posetalk("model info " + quote(c.file)), c.culprit, c.file);
  }
}

// --- model import: names and checksums, not this machine's paths --------------------------

TEST(ModelImport, RecordsTheFolderNameAndChecksumsNotThePath) {
  // Without ../shared beside the checkout this skips, unless POSETALK_SHARED
  // or CI=true says it must be there (tests/test_support.h).
  POSETALK_NEED_ICT_FACEKIT(kit, POSETALK_SOURCE_DIR);
  // The same kit at two places on this machine, under its own folder name.
  ScratchDir a, b;
  fs::create_directories(a / "deep/inside");
  fs::create_symlink(kit, a / "deep/inside/ict-facekit");
  fs::create_symlink(kit, b / "ict-facekit");
  auto r = test::posetalk("-q model import --ict " + quote(a / "deep/inside/ict-facekit") + " -o " + quote(a / "a.ptm"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::posetalk("-q model import --ict " + quote(b / "ict-facekit/") + " -o " + quote(b / "b.ptm"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string bytes = test::readFile(a / "a.ptm");
  EXPECT_TRUE(bytes == test::readFile(b / "b.ptm")) << "the model depends on where the kit was";
  EXPECT_FALSE(contains(bytes, a.path())) << "the model holds the importing machine's path";
  EXPECT_FALSE(contains(bytes, kit)) << "the model holds the kit's path";

  r = test::posetalk("model info " + quote(a / "a.ptm"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "imported from a folder ict-facekit: 10 identities, 53 expressions")) << r.out;
  EXPECT_TRUE(contains(r.out, "  made by     posetalk model import --ict")) << r.out;
  // The kit's neutral mesh, 10 identities, 53 expressions and vertex_indices.json.
  EXPECT_TRUE(contains(r.out, "  files       65 imported, SHA-256")) << r.out;
  EXPECT_FALSE(contains(r.out.substr(r.out.find('\n')), a.path())) << r.out;  // below the line naming the file
  // The digests are sha256sum's: checking them against the kit passes.
  std::string list;
  std::regex entry(R"(\n    ([0-9a-f]{64})  (\S+))");
  int entries = 0;
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), entry); it != std::sregex_iterator(); ++it, ++entries) {
    list += (*it)[1].str() + "  " + (*it)[2].str() + "\n";
  }
  EXPECT_EQ(entries, 65);
  std::ofstream(a / "SHA256SUMS") << list;
  const auto check = test::run("cd " + quote(kit) + " && sha256sum --quiet -c " + quote(a / "SHA256SUMS"));
  EXPECT_EQ(check.exitCode, 0) << check.out << check.err;
  EXPECT_TRUE(contains(list, sha256File(kit + "/generic_neutral_mesh.obj") + "  generic_neutral_mesh.obj\n")) << list;
}

TEST(ModelImport, Sha256MatchesTheStandardVectors) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256Hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  ScratchDir dir;
  std::string odd;  // lengths around the 55/56/64-byte padding edges, read in blocks
  for (int i = 0; i < 200003; ++i) odd += char(i * 7 + 3);
  std::ofstream(dir / "odd.bin", std::ios::binary) << odd;
  const auto sum = test::run("sha256sum " + quote(dir / "odd.bin"));
  EXPECT_EQ(sum.out.substr(0, 64), sha256File(dir / "odd.bin"));
  for (size_t n : {55, 56, 63, 64, 65, 119, 120}) {
    std::ofstream(dir / "n.bin", std::ios::binary) << odd.substr(0, n);
    EXPECT_EQ(test::run("sha256sum " + quote(dir / "n.bin")).out.substr(0, 64), sha256Hex(odd.substr(0, n))) << n;
  }
}

// --- outputs make their missing parent folders --------------------------------------------

void writePoses(const std::string& path, int n) {
  std::ofstream f(path);
  f << "frame,timestamp,pose_Tx,pose_Ty,pose_Tz,pose_Rx,pose_Ry,pose_Rz\n";
  for (int i = 0; i < n; ++i) f << i + 1 << "," << i / 30.0 << ",0,0,650,0," << 0.05 * i << ",0\n";
}

TEST(OutputFolders, EveryCommandMakesMissingParents) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 2);
  const std::string tiny = " --width 32 --height 32 -D samples=1 ";
  struct Case {
    std::string args, made;
  };
  for (const Case& c : std::vector<Case>{
           {"render --motion " + quote(dir / "poses.csv") + " -D camera.width=32 -D camera.height=32 -D samples=1 -o " +
                quote(dir / "out/f.####.png"), "out/f.0002.png"},
           {"synth --text Hi" + tiny + "-o " + quote(dir / "a/b/talk.mp4"), "a/b/talk.mp4"},
       }) {
    const auto r = test::posetalk("-q " + c.args);
    ASSERT_EQ(r.exitCode, 0) << c.args << ": " << r.err;
    EXPECT_TRUE(fs::exists(dir / c.made)) << c.made;
  }
  test::ffmpeg("-f lavfi -i sine=frequency=220:sample_rate=16000:duration=0.5 -c:a pcm_s16le " + quote(dir / "a.wav"));
  for (const Case& c : std::vector<Case>{
           {"features --audio " + quote(dir / "a.wav") + " -o " + quote(dir / "f/g/a.npy"), "f/g/a.json"},
           {"mux --frames " + quote(dir / "out") + " --audio " + quote(dir / "a.wav") + " -o " + quote(dir / "m/n/o.mp4"), "m/n/o.mp4"},
           {"predict --audio " + quote(dir / "a.wav") + " -o " + quote(dir / "p/q/take"), "p/q/take/coeffs.npy"},
           {"dataset synth -o " + quote(dir / "build/x/speakers") + " --speakers 1 --minutes 0.1 --clip-seconds 6",
            "build/x/speakers/dataset.json"},
       }) {
    const auto r = test::posetalk("-q " + c.args);
    ASSERT_EQ(r.exitCode, 0) << c.args << ": " << r.err;
    EXPECT_TRUE(fs::exists(dir / c.made)) << c.made;
  }
}

TEST(OutputFolders, AParentThatCannotBeMadeIsOneLine) {
  ScratchDir dir;
  writePoses(dir / "poses.csv", 2);
  std::ofstream(dir / "file") << "a regular file where a folder should be";
  test::ffmpeg("-f lavfi -i sine=frequency=220:sample_rate=16000:duration=0.3 -c:a pcm_s16le " + quote(dir / "a.wav"));
  struct Case {
    std::string args, culprit;
  };
  for (const Case& c : std::vector<Case>{
           {"render --motion " + quote(dir / "poses.csv") + " -D samples=1 -o " + quote(dir / "file/sub/f.####.png"),
            "cannot make folder " + dir / "file/sub" + ": " + dir / "file" + " is not a folder"},
           {"render --motion " + quote(dir / "poses.csv") + " -D samples=1 -o " + quote(dir / "file/f.####.png"),
            dir / "file" + " is not a folder"},
           {"features --audio " + quote(dir / "a.wav") + " -o " + quote(dir / "file/x/a.npy"), "cannot make folder"},
           {"synth --audio " + quote(dir / "a.wav") + " --width 32 --height 32 -o " + quote(dir / "file/x/t.mp4"), "cannot make folder"},
           {"dataset synth -o " + quote(dir / "file/x/speakers") + " --speakers 1 --minutes 0.1", dir / "file is not a folder"},
           {"predict --audio " + quote(dir / "a.wav") + " -o " + quote(dir / "file/take"), "cannot make folder"},
           {"eval --data " + quote(dir / "nope") + " --out " + quote(dir / "file/x"), "nope"},
       }) {
    expectOneLineError(test::posetalk(c.args), c.culprit, c.args);
  }
  EXPECT_EQ(test::readFile(dir / "file"), "a regular file where a folder should be");
  // A failed run leaves no folder it made behind.
  const auto r = test::posetalk("render --motion " + quote(dir / "poses.csv") + " --frames 1-9 -o " + quote(dir / "new/f.####.png"));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_FALSE(fs::exists(dir / "new"));
  std::ofstream(dir / "cut.wav", std::ios::binary) << test::readFile(dir / "a.wav").substr(0, 2000);
  const auto cut = test::posetalk("synth --audio " + quote(dir / "cut.wav") + " --width 32 --height 32 -o " + quote(dir / "new2/deep/t.mp4"));
  EXPECT_NE(cut.exitCode, 0);
  EXPECT_FALSE(fs::exists(dir / "new2")) << cut.err;
}

// --- a predict folder holds one take ------------------------------------------------------

TEST(Predict, AFolderHoldsOneTake) {
  ScratchDir dir;
  const std::string take = dir / "take";
  ASSERT_EQ(test::posetalk("-q predict --text 'A longer first take, with several words in it.' -o " + quote(take)).exitCode, 0);
  ASSERT_TRUE(fs::exists(take + "/coeffs.npy"));
  // A shorter take of poses only: the first take's coefficients go with it.
  auto r = test::posetalk("-q predict --text 'Short.' --face-model none -o " + quote(take));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_FALSE(fs::exists(take + "/coeffs.npy")) << "an earlier take's coeffs.npy was left";
  r = test::posetalk("-q render --motion " + quote(take) + " -D camera.width=32 -D camera.height=32 -D samples=1 --frames 1 -o " +
                     quote(dir / "f.####.png"));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  // A run that fails leaves the take there untouched, and no temporary file.
  ASSERT_EQ(test::posetalk("-q predict --text 'Another take.' -o " + quote(take)).exitCode, 0);
  const std::string poses = test::readFile(take + "/poses.csv"), coeffs = test::readFile(take + "/coeffs.npy");
  std::ofstream(dir / "bad.face") << "POSETALK-FACE-MODEL\n{}\n";
  expectOneLineError(test::posetalk("predict --text 'Yet another.' --face-model " + quote(dir / "bad.face") + " -o " + quote(take)),
                     "bad.face", "a bad face model");
  expectOneLineError(test::posetalk("predict --text 'Yet another.' --face-model none --pose-model " + quote(dir / "bad.face") + " -o " +
                                    quote(take)),
                     "bad.face", "a bad pose model");
  EXPECT_TRUE(test::readFile(take + "/poses.csv") == poses);
  EXPECT_TRUE(test::readFile(take + "/coeffs.npy") == coeffs);
  for (const auto& e : fs::directory_iterator(take)) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(name == "poses.csv" || name == "coeffs.npy") << "left in the take: " << name;
  }
}

// --- scripts/evaluate-default-models.sh ---------------------------------------------------

// The script's steps with a stand-in posetalk that records its arguments and
// makes the files each step names with -o/--out: on a fresh checkout the work
// folder's parents are made, every step is announced, and a second run
// reuses what the first made.
TEST(Scripts, EvaluateDefaultModelsRunsItsStepsOnAFreshCheckout) {
  ScratchDir dir;
  const std::string fake = dir / "posetalk";
  std::ofstream(fake) << "#!/bin/sh\n"
                         "echo \"$*\" >> \"$CALLS\"\n"
                         "while [ $# -gt 0 ]; do\n"
                         "  case \"$1\" in\n"
                         "    -o|--out) case \"$2\" in *speakers|*eval) mkdir \"$2\";; *) : > \"$2\";; esac;;\n"
                         "  esac\n"
                         "  shift\n"
                         "done\n";
  fs::permissions(fake, fs::perms::owner_all);
  const std::string work = dir / "fresh/build/default-models";  // nothing of it exists
  const std::string script = POSETALK_SOURCE_DIR "/scripts/evaluate-default-models.sh";
  const std::string env = "CALLS=" + quote(dir / "calls") + " POSETALK=" + quote(fake) + " WORK=" + quote(work) + " ";
  auto r = test::run(env + "sh " + quote(script));
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  const std::string calls = test::readFile(dir / "calls");
  const std::vector<std::string> expected = {
      "dataset synth -o " + work + "/speakers --speakers 5 --minutes 10 --seed 0",
      "train posegan --no-gan --data " + work + "/speakers --speaker ada --init models/cnn.pose -o " + work + "/cnn-ada.pose",
      "--speaker emil --init models/cnn.pose -o " + work + "/cnn-emil.pose --epochs 20 --batch 16 --stride 20",
      "eval --data " + work + "/speakers --posegan models/posegan-{speaker}.pose --cnn " + work + "/cnn-{speaker}.pose",
      "--fixed-identity models/pgface-fixed-identity.face --out " + work + "/eval",
      "figures --eval " + work + "/eval"};
  size_t at = 0;
  for (const std::string& e : expected) {
    const size_t found = calls.find(e, at);
    ASSERT_NE(found, std::string::npos) << "missing, or out of order: " << e << "\ncalls:\n" << calls;
    at = found;
  }
  // Each step says what it is doing and when, as it starts.
  const std::regex step(R"(== \d\d:\d\d:\d\d [a-zA-Z])");
  const std::ptrdiff_t steps = std::distance(std::sregex_iterator(r.out.begin(), r.out.end(), step), std::sregex_iterator());
  EXPECT_EQ(steps, 9) << r.out;  // dataset, 5 CNNs, eval, figures, done
  EXPECT_TRUE(contains(r.out, "dataset: 5 synthetic speakers x 10 minutes into " + work + "/speakers")) << r.out;
  // Run again: only eval and figures are left to do.
  fs::remove(dir / "calls");
  r = test::run(env + "sh " + quote(script));
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  const std::string again = test::readFile(dir / "calls");
  EXPECT_FALSE(contains(again, "train ")) << again;
  EXPECT_FALSE(contains(again, "dataset synth")) << again;
  EXPECT_TRUE(contains(again, "eval --data")) << again;
  EXPECT_TRUE(contains(r.out, "reusing " + work + "/cnn-emil.pose")) << r.out;
  // The header states the running time in minutes, with no placeholder left.
  const std::string header = test::readFile(script);
  EXPECT_TRUE(std::regex_search(header, std::regex(R"(# Running time on 2 cores, from a fresh checkout: about \d+ minutes)"))) << header;
  EXPECT_FALSE(std::regex_search(header, std::regex("[A-Z]+_TIME"))) << header;
}

}  // namespace
}  // namespace posetalk
