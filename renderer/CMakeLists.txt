# renderer: camera, lights, materials, Embree ray tracing, image output.
# Never links LibTorch, and knows nothing of audio or learning.
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
add_library(posetalk_renderer renderer.cpp image_output.cpp scene.cpp)
target_link_libraries(posetalk_renderer PUBLIC Eigen3::Eigen
                      PRIVATE embree TBB::tbb OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json posetalk_core posetalk_warnings)
target_compile_options(posetalk_renderer PRIVATE -fno-math-errno -fno-trapping-math)
