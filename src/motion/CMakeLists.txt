# motion: head motion and face shape from audio: the loudness-driven
# mean-pose placeholder and PoseGAN (LibTorch, kept inside posegan.cpp: each
# translation unit that includes torch costs ~16 s and ~1 GB to compile).
find_package(Torch REQUIRED)
# Data-parallel training (c10d over TCP) on its own: vid2vid/ trains with it
# too and needs nothing else of motion.
add_library(posetalk_data_parallel data_parallel.cpp)
target_link_libraries(posetalk_data_parallel PUBLIC posetalk_core PRIVATE ${TORCH_LIBRARIES} posetalk_warnings)
add_library(posetalk_motion loudness_motion.cpp posegan.cpp pose_postfilter.cpp pgface.cpp learned_motion.cpp pose_baselines.cpp lip_closure.cpp)
target_link_libraries(posetalk_motion PUBLIC posetalk_audio posetalk_face posetalk_data posetalk_data_parallel
                      PRIVATE ${TORCH_LIBRARIES} posetalk_warnings)
