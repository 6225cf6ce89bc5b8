# video: the MP4 writer (H.264 + AAC), A/V lockstep, frame sequences on disk, and
# the video reader (vid2vid's training targets).
add_library(posetalk_video mp4_writer.cpp av_sync.cpp frame_sequence.cpp video_reader.cpp)
target_link_libraries(posetalk_video PUBLIC posetalk_core
                      PRIVATE PkgConfig::FFMPEG OpenImageIO::OpenImageIO Threads::Threads posetalk_warnings)
