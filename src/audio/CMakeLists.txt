# audio: decoding and resampling any audio FFmpeg reads; (later) features.
add_library(posetalk_audio audio_decoder.cpp wav_writer.cpp)
target_link_libraries(posetalk_audio PUBLIC posetalk_core PRIVATE PkgConfig::FFMPEG posetalk_warnings)
