// The command-line options several commands share: the encoding settings
// (`mux`, `synth`), the scene (`render`, `synth`), and the global ones.
#pragma once

#include <CLI/CLI.hpp>

#include "src/app/commands.h"
#include "src/pipeline/head_video.h"
#include "src/pipeline/mux.h"

namespace posetalk {

void addEncodingOptions(CLI::App& cmd, EncodingOptions& options);

// --scene, -D and --model on a command (synth, render).
void addSceneOptions(CLI::App& cmd, HeadVideoOptions& options);

// The scene options with --threads and --seed applied (the pipeline takes
// them as options, not from globals).
HeadVideoOptions withGlobalOptions(HeadVideoOptions options);

// "A-B", "A-" (to the end) or "A": frames numbered from 1, as render's
// --frames; 0-based [first, end) for the pipeline. Throws a UsageError naming `option`.
FrameRange parseFrameRange(const std::string& text, const std::string& option);

// Applies --quiet/--verbose; called once, by main, before any command runs.
void applyGlobalOptions();

}  // namespace posetalk
