# renderer: scenes, camera, lights, materials, Embree tracing -- issue 3.
# Never links LibTorch.
add_library(posetalk_renderer INTERFACE)
