# motion: head motion and face shape from audio. For now the loudness-driven
# mean-pose baseline; PoseGAN, PGFace and the other baselines (LibTorch) land
# with issue 5.
add_library(posetalk_motion loudness_motion.cpp)
target_link_libraries(posetalk_motion PUBLIC posetalk_audio posetalk_face PRIVATE posetalk_warnings)
