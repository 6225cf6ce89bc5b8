# pipeline: synth as a library call (options in, MP4 and exports out), and
# the pieces render, mux and the tests share: a scene's head rendered per
# frame, the muxing step, and what commands fall back to (the shipped models).
add_library(posetalk_pipeline synth.cpp batch.cpp head_video.cpp head_rendering.cpp mux.cpp defaults.cpp)
target_link_libraries(posetalk_pipeline PUBLIC posetalk_face posetalk_renderer posetalk_video posetalk_audio posetalk_motion
                      posetalk_export posetalk_vid2vid posetalk_data posetalk_core PRIVATE posetalk_warnings)
# The shipped models (models/, trained by scripts/train-default-models.sh):
# an installed posetalk finds them in its data folder, relative to the binary
# (POSETALK_DATA_FROM_BIN, e.g. ../share/posetalk); build/posetalk in the source tree's.
target_compile_definitions(posetalk_pipeline PRIVATE POSETALK_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                           POSETALK_DATA_FROM_BIN="${POSETALK_DATA_FROM_BIN}")
