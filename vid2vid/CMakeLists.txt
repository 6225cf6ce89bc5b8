# vid2vid: the Chan-style image-to-image generator from rendered heads to a
# person's real-looking frames (LibTorch, only in vid2vid.cpp), and its
# evaluation (image_metrics.cpp, no torch).
find_package(Torch REQUIRED)
find_package(dnnl REQUIRED)  # oneDNN (LibTorch's own) directly: the Winograd kernel for the generator's residual blocks
add_library(posetalk_vid2vid vid2vid.cpp image_metrics.cpp)
target_link_libraries(posetalk_vid2vid PUBLIC posetalk_core posetalk_data_parallel PRIVATE ${TORCH_LIBRARIES} DNNL::dnnl posetalk_warnings)
