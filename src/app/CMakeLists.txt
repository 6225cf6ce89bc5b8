# app: the `posetalk` CLI. Argument parsing and wiring only.
add_executable(posetalk main.cpp cmd_mux.cpp cmd_synth.cpp cmd_planned.cpp cmd_model.cpp encoding_options.cpp)
target_compile_definitions(posetalk PRIVATE POSETALK_VERSION="${PROJECT_VERSION}")
target_link_libraries(posetalk PRIVATE posetalk_audio posetalk_video posetalk_data posetalk_face posetalk_core
                      CLI11::CLI11 posetalk_warnings)
set_target_properties(posetalk PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
