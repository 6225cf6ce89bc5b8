// synth --batch (issue 18 item 1): many videos from one process, broken rows
// reported without stopping the others, a report, --resume.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "src/core/csv.h"
#include "tests/test_support.h"

namespace posetalk::test {
namespace {

namespace fs = std::filesystem;

const char* kTiny = " -D camera.width=64 -D camera.height=64 -D samples=1 --preset ultrafast";

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// The report's rows by item: status, frames.
std::map<int, std::pair<std::string, int>> reportRows(const std::string& path) {
  std::map<int, std::pair<std::string, int>> rows;
  std::istringstream in(readFile(path));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "item,output,status,seconds,frames,error");
  std::vector<std::string> cells;
  while (std::getline(in, line)) {
    EXPECT_TRUE(splitQuotedCsvLine(line, cells)) << line;
    EXPECT_EQ(cells.size(), 6u) << line;
    if (cells.size() == 6) rows[std::stoi(cells[0])] = {cells[2], std::stoi(cells[4])};
  }
  return rows;
}

TEST(SynthBatch, TwentyItemsWithTwoBrokenGiveEighteenVideosAReportAndExit1AndResumeRedoesOnlyTheMissing) {
  ScratchDir dir;
  fs::create_directories(dir / "in");
  ffmpeg("-f lavfi -i sine=frequency=220:duration=1.2 -ar 16000 " + quote(dir / "in/tone.wav"));
  write(dir / "in/broken.wav", "RIFF this is not a WAV file at all");
  // 18 good rows (audio and text, a text with a comma quoted, a per-row
  // speaker, seed and override) and 2 broken ones, at lines 7 and 15.
  std::string jobs = "# a comment line, then the header\naudio,text,output,speaker,seed,overrides\n";
  int line = 2;
  std::map<int, std::string> outputs;
  for (int i = 0; i < 20; ++i) {
    ++line;
    const std::string out = "out/v" + std::to_string(i) + ".mp4";
    if (line == 7) {
      jobs += "in/missing.wav,," + out + ",,,\n";
    } else if (line == 15) {
      jobs += "in/broken.wav,," + out + ",,,\n";
    } else if (i % 2 == 0) {
      jobs += "in/tone.wav,," + out + (i == 2 ? ",boris,3," : ",,,") + (i == 6 ? "\"background=[0.5,0.1,0.1]\"\n" : "\n");
      outputs[line] = out;
    } else {
      jobs += ",\"Hello, number " + std::to_string(i) + ".\"," + out + ",,,\n";
      outputs[line] = out;
    }
  }
  write(dir / "jobs.csv", jobs);
  const std::string report = dir / "report.csv";
  const std::string command = "synth --batch " + quote(dir / "jobs.csv") + " --report " + quote(report) + kTiny;
  CommandResult r = posetalk(command);
  EXPECT_EQ(r.exitCode, 1) << r.err;
  std::vector<std::string> failures;
  for (const std::string& l : r.errLines()) {
    if (l.rfind("synth --batch: ", 0) == 0 && l.find(".csv:") != std::string::npos) failures.push_back(l);
  }
  ASSERT_EQ(failures.size(), 2u) << r.err;
  EXPECT_NE(failures[0].find("jobs.csv:7 (") , std::string::npos) << failures[0];
  EXPECT_NE(failures[0].find("missing.wav"), std::string::npos) << failures[0];
  EXPECT_NE(failures[1].find("jobs.csv:15 ("), std::string::npos) << failures[1];
  EXPECT_NE(failures[1].find("broken.wav"), std::string::npos) << failures[1];
  EXPECT_NE(r.err.find("2 of 20 items failed"), std::string::npos) << r.err;
  for (const auto& [l, out] : outputs) EXPECT_TRUE(fs::is_regular_file(dir / out)) << out;
  EXPECT_FALSE(fs::exists(dir / "out/v4.mp4"));  // the broken rows' videos
  EXPECT_FALSE(fs::exists(dir / "out/v12.mp4"));
  auto rows = reportRows(report);
  ASSERT_EQ(rows.size(), 20u);
  int done = 0;
  for (const auto& [l, row] : rows) {
    if (l == 7 || l == 15) {
      EXPECT_EQ(row.first, "failed") << l;
    } else {
      EXPECT_EQ(row.first, "done") << l;
      EXPECT_GE(row.second, 36) << l;  // 1.2 s of tone at 30 fps
      ++done;
    }
  }
  EXPECT_EQ(done, 18);

  // A batch item is the same video as synth makes of it alone.
  const std::string alone = dir / "alone.mp4";
  CommandResult single = posetalk("synth --audio " + quote(dir / "in/tone.wav") + " -o " + quote(alone) + kTiny);
  ASSERT_EQ(single.exitCode, 0) << single.err;
  EXPECT_EQ(readFile(alone), readFile(dir / "out/v0.mp4"));
  // The per-row speaker, seed and override changed what they should.
  EXPECT_NE(readFile(dir / "out/v2.mp4"), readFile(dir / "out/v0.mp4"));
  EXPECT_NE(readFile(dir / "out/v6.mp4"), readFile(dir / "out/v0.mp4"));

  // --resume: only the two removed videos are made again.
  const auto kept = fs::last_write_time(dir / "out/v1.mp4");
  fs::remove(dir / "out/v2.mp4");
  fs::remove(dir / "out/v3.mp4");
  r = posetalk(command + " --resume");
  EXPECT_EQ(r.exitCode, 1) << r.err;  // the broken rows still fail
  rows = reportRows(report);
  int skipped = 0, redone = 0;
  for (const auto& [l, row] : rows) {
    skipped += row.first == "skipped";
    redone += row.first == "done";
  }
  EXPECT_EQ(skipped, 16);
  EXPECT_EQ(redone, 2);
  EXPECT_TRUE(fs::is_regular_file(dir / "out/v2.mp4"));
  EXPECT_TRUE(fs::is_regular_file(dir / "out/v3.mp4"));
  EXPECT_EQ(fs::last_write_time(dir / "out/v1.mp4"), kept);
}

TEST(SynthBatch, ItemsMadeTwoAtATimeAreTheSameBytes) {
  ScratchDir dir;
  ffmpeg("-f lavfi -i sine=frequency=300:duration=1 -ar 22050 " + quote(dir / "tone.wav"));
  for (const char* folder : {"one", "two"}) {
    write(dir / folder + std::string(".csv"), std::string("text,audio,output\n") + "Good morning.,," + folder +
                                                  "/a.mp4\n,tone.wav," + folder + "/b.mp4\n\"One, two, three.\",," +
                                                  folder + "/c.mp4\n,tone.wav," + folder + "/d.mp4\n");
  }
  CommandResult r = posetalk("synth --batch " + quote(dir / "one.csv") + " --report " + quote(dir / "r1.csv") + kTiny);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = posetalk("synth --batch " + quote(dir / "two.csv") + " --jobs 2 --report " + quote(dir / "r2.csv") + kTiny);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* v : {"a", "b", "c", "d"}) {
    EXPECT_EQ(readFile(dir / "one/" + v + ".mp4"), readFile(dir / "two/" + v + ".mp4")) << v;
  }
}

TEST(SynthBatch, ABadJobsFileIsOneLineAndWritesNothing) {
  ScratchDir dir;
  struct Case {
    std::string csv, expected;
  };
  const std::vector<Case> cases = {
      {"audio,output,colour\nx.wav,x.mp4,red\n", "unknown column \"colour\""},
      {"audio,text\nx.wav,\n", "no output column"},
      {"output,speaker\nx.mp4,ada\n", "neither an audio nor a text column"},
      {"text,output\n\"unclosed,x.mp4\n", "jobs.csv:2: a quoted cell is not closed"},
      {"", "no header line"},
  };
  for (const Case& c : cases) {
    write(dir / "jobs.csv", c.csv);
    const CommandResult r = posetalk("synth --batch " + quote(dir / "jobs.csv") + " --report " + quote(dir / "r.csv"));
    EXPECT_EQ(r.exitCode, 1) << c.csv;
    ASSERT_EQ(r.errLines().size(), 1u) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "r.csv"));
    EXPECT_FALSE(fs::exists(dir / "x.mp4"));
  }
  CommandResult r = posetalk("synth --batch " + quote(dir / "none.csv"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("none.csv: no such jobs CSV"), std::string::npos) << r.err;
  r = posetalk("synth --batch " + quote(dir / "jobs.csv") + " -o x.mp4");
  EXPECT_EQ(r.exitCode, 2) << r.err;
  r = posetalk("synth --resume -o " + quote(dir / "x.mp4"));
  EXPECT_EQ(r.exitCode, 2) << r.err;
  r = posetalk("synth");
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("-o: required"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace posetalk::test
