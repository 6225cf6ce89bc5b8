# eval: the paper's metrics and checks: the one-class SVM of Table 1 and the
# speaker-separability check on datasets (libsvm), the learned models'
# Tables 1-4 (a LibTorch speaker classifier), the motion-realism measures of
# Table 5 (motion_realism.cpp, no torch), and figures of their CSVs.
find_package(Torch REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
add_library(posetalk_eval dataset_checks.cpp model_eval.cpp motion_realism.cpp speaker_classifier.cpp)
target_include_directories(posetalk_eval PRIVATE "${LIBSVM_INCLUDE_DIR}")
target_link_libraries(posetalk_eval PUBLIC posetalk_data posetalk_motion PRIVATE "${LIBSVM_LIBRARY}" ${TORCH_LIBRARIES} posetalk_warnings)
# figures: plots of eval's CSVs with cairo (PNG, SVG). The library needs no
# torch (it reads only the CSVs).
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo cairo-svg)
add_library(posetalk_figures figures.cpp)
target_link_libraries(posetalk_figures PUBLIC posetalk_core PRIVATE PkgConfig::CAIRO posetalk_warnings)
# video_eval: lip sync and head motion measured on any MP4 with sound (dlib's
# HOG face detector and 68-point shape predictor; PocketSphinx's phones for
# the lip closure). No torch: it reads only the video.
find_package(dlib REQUIRED)
add_library(posetalk_video_eval video_eval.cpp face_proportions.cpp)
target_link_libraries(posetalk_video_eval PUBLIC posetalk_audio posetalk_core Eigen3::Eigen
                      PRIVATE dlib::dlib posetalk_video posetalk_face posetalk_warnings)
