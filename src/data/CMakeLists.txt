# data: datasets and synthetic speakers (issue 4); for now the espeak-ng speech
# synthesizer behind the bundled sample speech.
add_library(posetalk_data speech_synthesizer.cpp pose_csv.cpp pose_preprocessing.cpp)
target_link_libraries(posetalk_data PUBLIC posetalk_core posetalk_face PRIVATE PkgConfig::ESPEAK posetalk_warnings)
