# video: the MP4 writer (H.264 + AAC), A/V lockstep, and frame sequences on disk.
add_library(posetalk_video mp4_writer.cpp av_sync.cpp frame_sequence.cpp)
target_link_libraries(posetalk_video PUBLIC posetalk_core
                      PRIVATE PkgConfig::FFMPEG OpenImageIO::OpenImageIO Threads::Threads posetalk_warnings)
