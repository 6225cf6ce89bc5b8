# vid2vid: the Chan-style image-to-image generator (LibTorch) -- issue 6.
add_library(posetalk_vid2vid INTERFACE)
