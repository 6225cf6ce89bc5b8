# motion: PoseGAN, PGFace, baselines, training and inference (LibTorch) -- issue 5.
add_library(posetalk_motion INTERFACE)
