#include "src/pipeline/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "src/core/atomic_output.h"
#include "src/core/csv.h"
#include "src/core/error.h"
#include "src/core/input_file.h"
#include "src/core/progress.h"
#include "src/video/video_reader.h"

namespace posetalk {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kColumns = {"audio",      "text",       "output", "speaker", "scene", "model",
                                           "pose_model", "face_model", "seed",   "overrides"};

// A path from the jobs file, relative to the file's folder.
std::string fromJobs(const fs::path& folder, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (folder / path).lexically_normal().string();
}

// A model option's value: a keyword of synth's, or a path.
std::string modelCell(const fs::path& folder, const std::string& cell, std::initializer_list<const char*> keywords) {
  for (const char* k : keywords) {
    if (cell == k) return cell;
  }
  return fromJobs(folder, cell);
}

// A CSV cell as the report writes it: quoted when it holds a comma or quote.
std::string reportCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A message on one line (a library's text may hold newlines).
std::string oneLine(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

// The item's speech, for messages: its audio file, or the start of its text.
std::string speechOf(const SynthOptions& o) {
  if (!o.audio.empty()) return o.audio;
  const std::string t = printableCell(o.text);
  return "text \"" + t + "\"";
}

}  // namespace

std::vector<BatchItem> readBatch(const std::string& jobsPath, const SynthOptions& defaults) {
  const std::string bytes = readRegularFile(jobsPath, "jobs CSV");
  const fs::path folder = fs::path(jobsPath).parent_path();
  std::istringstream in(bytes);
  std::string line;
  int number = 0;
  std::map<std::string, size_t> column;
  std::vector<std::string> cells;
  std::vector<BatchItem> items;
  std::map<std::string, int> outputs;  // normalized output -> first line
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trimCsvCell(line).empty() || trimCsvCell(line)[0] == '#') continue;
    if (!splitQuotedCsvLine(line, cells)) fail("{}:{}: a quoted cell is not closed on its line", jobsPath, number);
    if (column.empty()) {  // the header
      for (size_t i = 0; i < cells.size(); ++i) {
        if (std::find(kColumns.begin(), kColumns.end(), cells[i]) == kColumns.end()) {
          fail("{}:{}: unknown column \"{}\" (the columns: audio, text, output, speaker, scene, model, pose_model, "
               "face_model, seed, overrides)",
               jobsPath, number, printableCell(cells[i]));
        }
        if (!column.emplace(cells[i], i).second) fail("{}:{}: column {} is named twice", jobsPath, number, cells[i]);
      }
      if (!column.count("output")) fail("{}:{}: the header has no output column", jobsPath, number);
      if (!column.count("audio") && !column.count("text")) {
        fail("{}:{}: the header has neither an audio nor a text column", jobsPath, number);
      }
      continue;
    }
    auto cell = [&](const char* name) -> std::string {
      const auto it = column.find(name);
      return it == column.end() || it->second >= cells.size() ? std::string() : cells[it->second];
    };
    BatchItem item;
    item.line = number;
    SynthOptions& o = item.options;
    o = defaults;
    o.audio = fromJobs(folder, cell("audio"));
    o.text = cell("text");
    o.output = fromJobs(folder, cell("output"));
    if (!cell("speaker").empty()) o.speaker = cell("speaker");
    if (!cell("scene").empty()) o.video.scene = fromJobs(folder, cell("scene"));
    if (!cell("model").empty()) o.video.model = modelCell(folder, cell("model"), {"builtin"});
    if (!cell("pose_model").empty()) o.poseModel = modelCell(folder, cell("pose_model"), {"posegan", "mean", "random", "nn", "cnn"});
    if (!cell("face_model").empty()) o.faceModel = modelCell(folder, cell("face_model"), {"pgface", "loudness"});
    std::stringstream overrides(cell("overrides"));
    for (std::string d; std::getline(overrides, d, ';');) {
      if (!trimCsvCell(d).empty()) o.video.overrides.push_back(trimCsvCell(d));
    }
    if (cells.size() > column.size()) {
      item.problem = fmt::format("{} cells, but the header names {} columns", cells.size(), column.size());
    } else if (o.output.empty()) {
      item.problem = "no output";
    } else if (o.audio.empty() == o.text.empty()) {
      item.problem = o.audio.empty() ? "neither audio nor text" : "both audio and text; give one";
    } else if (const std::string seed = cell("seed"); !seed.empty()) {
      double v = 0;
      if (!parseCsvNumber(seed, v) || v < 0 || v != std::floor(v) || v > 9007199254740992.0) {
        item.problem = fmt::format("seed \"{}\": expected a whole number >= 0", printableCell(seed));
      } else {
        o.seed = uint64_t(v);
      }
    }
    if (item.problem.empty()) {
      std::error_code ec;  // a path the system cannot resolve is compared as written
      fs::path resolved = fs::weakly_canonical(o.output, ec);
      if (ec) resolved = fs::path(o.output).lexically_normal();
      const std::string key = resolved.string();
      const auto [it, fresh] = outputs.emplace(key, number);
      if (!fresh) item.problem = fmt::format("output {} is also line {}'s", o.output, it->second);
    }
    items.push_back(std::move(item));
  }
  if (column.empty()) fail("{}: no header line (expected e.g. audio,output)", jobsPath);
  return items;
}

bool isCompleteVideo(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return false;
  try {
    VideoReader video(path);
    std::vector<uint8_t> rgb;
    return video.next(rgb);
  } catch (const Error&) {
    return false;
  }
}

BatchSummary runBatch(const BatchOptions& options) {
  const std::vector<BatchItem> items = readBatch(options.jobs, options.defaults);
  AtomicOutput report(options.report, "--report", OutputAccess::Sequential);  // unwritable: fail before the work

  struct Outcome {
    std::string status = "failed", error;
    double seconds = 0;
    int64_t frames = 0;
  };
  std::vector<Outcome> outcomes(items.size());
  const int parallel = std::clamp(options.parallel, 1, std::max(1, int(items.size())));
  // Each item renders on its share of the cores: the bytes do not depend on it.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const int threadsEach = options.defaults.threads > 0 ? options.defaults.threads : std::max(1, int(cores) / parallel);
  ProgressBar progress("synth --batch", int64_t(items.size()), "videos", true);
  std::atomic<size_t> next{0};
  std::atomic<int64_t> finished{0};
  std::mutex print;
  auto worker = [&] {
    SynthSession session;
    for (size_t i; (i = next++) < items.size();) {
      const BatchItem& item = items[i];
      Outcome& out = outcomes[i];
      const auto start = std::chrono::steady_clock::now();
      if (item.problem.empty() && options.resume && isCompleteVideo(item.options.output)) {
        out.status = "skipped";
      } else if (!item.problem.empty()) {
        out.error = item.problem;
      } else {
        try {
          SynthOptions o = item.options;
          o.threads = threadsEach;
          o.progressLabel.clear();
          const SynthResult r = synthesize(o, &session);
          out.status = "done";
          out.frames = r.frames;
        } catch (const std::exception& e) {
          out.error = oneLine(e.what());
        }
      }
      out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::lock_guard<std::mutex> lock(print);
      if (out.status == "failed") {
        std::fprintf(stderr, "synth --batch: %s:%d (%s): %s\n", options.jobs.c_str(), item.line,
                     speechOf(item.options).c_str(), out.error.c_str());
      }
      progress.update(++finished);
    }
  };
  std::vector<std::thread> workers;
  for (int w = 1; w < parallel; ++w) workers.emplace_back(worker);
  worker();
  for (std::thread& t : workers) t.join();
  progress.finish();

  BatchSummary summary;
  std::string csv = "item,output,status,seconds,frames,error\n";
  for (size_t i = 0; i < items.size(); ++i) {
    const Outcome& o = outcomes[i];
    summary.done += o.status == "done";
    summary.skipped += o.status == "skipped";
    summary.failed += o.status == "failed";
    csv += fmt::format("{},{},{},{:.2f},{},{}\n", items[i].line, reportCell(items[i].options.output), o.status, o.seconds,
                       o.frames, reportCell(o.error));
  }
  {
    std::ofstream f(report.temp(), std::ios::binary);
    f << csv;
    f.close();
    if (!f) fail("--report {}: cannot write: {}", options.report, std::strerror(errno));
  }
  report.commit();
  return summary;
}

}  // namespace posetalk
