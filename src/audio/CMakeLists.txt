# audio: decoding and resampling any audio FFmpeg reads; per-frame speech features.
# FFTW (single precision): the spectra behind the MFCCs.
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
add_library(posetalk_audio audio_decoder.cpp wav_writer.cpp speech_features.cpp resample.cpp)
target_link_libraries(posetalk_audio PUBLIC posetalk_core PRIVATE PkgConfig::FFMPEG PkgConfig::FFTW3F posetalk_warnings)
