# motion: head motion and face shape from audio: the loudness-driven
# mean-pose placeholder and PoseGAN (LibTorch, kept inside posegan.cpp: each
# translation unit that includes torch costs ~16 s and ~1 GB to compile).
find_package(Torch REQUIRED)
add_library(posetalk_motion loudness_motion.cpp posegan.cpp data_parallel.cpp pose_postfilter.cpp pgface.cpp learned_motion.cpp pose_baselines.cpp lip_closure.cpp)
target_link_libraries(posetalk_motion PUBLIC posetalk_audio posetalk_face posetalk_data
                      PRIVATE ${TORCH_LIBRARIES} posetalk_warnings)
