// `posetalk synth --batch jobs.csv`: many videos from one process, the heads
// made once (SynthSession), a failed item reported without stopping the
// others, and a report of every item at the end.
//
// jobs.csv has a header line naming its columns, in any order:
//   audio, text     the speech (one of the two per row)
//   output          the MP4 to write (required)
//   speaker, scene, model, pose_model, face_model, seed
//                   as synth's options of the same names (empty: the command's)
//   overrides       -D scene overrides, separated by ';': camera.width=256;samples=1
// Cells may be quoted ("Hello, world."). Relative paths are relative to the
// folder jobs.csv is in. Blank lines and lines starting with # are skipped.
#pragma once

#include <string>
#include <vector>

#include "src/pipeline/synth.h"

namespace posetalk {

struct BatchItem {
  int line = 0;  // in jobs.csv, from 1
  SynthOptions options;
  std::string problem;  // why the row cannot be run, or empty
};

// The items of a jobs file; each starts from `defaults`. Throws Error naming
// the file (and line) if it cannot be read or its header is wrong; a bad row
// becomes an item with a problem, so the others still run.
std::vector<BatchItem> readBatch(const std::string& jobsPath, const SynthOptions& defaults);

struct BatchOptions {
  std::string jobs;    // jobs.csv
  std::string report;  // the report CSV: item, output, status, seconds, frames, error
  bool resume = false;  // skip items whose output exists and decodes
  int parallel = 1;     // items at once (each then renders on cores / parallel threads)
  SynthOptions defaults;
};

struct BatchSummary {
  int done = 0, skipped = 0, failed = 0;
};

// Runs every item; prints one line per failed item (the jobs file's line, the
// item's speech and why) on stderr and writes the report. Throws only for a
// jobs file that cannot be read or a report that cannot be written.
BatchSummary runBatch(const BatchOptions& options);

// Whether `path` is a finished video: a regular file that opens and has a
// first frame (posetalk's MP4s appear only when complete, by rename).
bool isCompleteVideo(const std::string& path);

}  // namespace posetalk
