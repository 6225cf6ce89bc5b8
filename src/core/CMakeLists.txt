# core: what every module needs and nothing domain-specific: user-facing errors,
# output files that appear only when complete, the progress bar.
find_package(fmt REQUIRED)
add_library(posetalk_core atomic_output.cpp progress.cpp npy.cpp)
target_link_libraries(posetalk_core PUBLIC fmt::fmt PRIVATE posetalk_warnings)
