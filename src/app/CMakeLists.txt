# app: the `posetalk` CLI. Argument parsing and wiring only. The wiring that
# tests and benchmarks share is a library of its own.
add_library(posetalk_app_support global_options.cpp encoding_options.cpp vid2vid_frames.cpp)
target_link_libraries(posetalk_app_support PUBLIC posetalk_pipeline posetalk_face posetalk_renderer posetalk_video posetalk_data posetalk_audio posetalk_vid2vid
                      CLI11::CLI11 PRIVATE posetalk_warnings)
add_executable(posetalk main.cpp model_info.cpp cmd_mux.cpp cmd_synth.cpp cmd_groups.cpp cmd_figures.cpp cmd_model.cpp cmd_render.cpp cmd_export.cpp motion_folder.cpp cmd_features.cpp cmd_dataset.cpp cmd_train.cpp cmd_eval.cpp)
target_link_libraries(posetalk PRIVATE posetalk_app_support posetalk_audio posetalk_video posetalk_data posetalk_eval posetalk_video_eval posetalk_figures posetalk_face posetalk_export posetalk_motion posetalk_vid2vid posetalk_core
                      CLI11::CLI11 nlohmann_json::nlohmann_json posetalk_warnings)
set_target_properties(posetalk PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
