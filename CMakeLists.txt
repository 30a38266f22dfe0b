cmake_minimum_required(VERSION 3.25)
project(jolimas VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(JM_ASAN "Build with address and undefined-behaviour sanitizers" OFF)
option(JM_FUZZ "Build the libFuzzer harnesses (clang)" OFF)
add_compile_options(-Wall -Wextra -Werror $<$<COMPILE_LANGUAGE:C>:-Wmissing-prototypes>)
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-format-truncation)
endif()
add_compile_definitions(_DEFAULT_SOURCE _XOPEN_SOURCE=700)
if(JM_ASAN)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(JM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)  # reads COLMAP databases (sfm/colmap_db.c)
pkg_check_modules(AVFORMAT REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil)  # a video's frame timestamps (io/stream.c)
find_package(OpenMP REQUIRED)
find_package(OpenEXR 3.1 REQUIRED CONFIG)
find_library(M_LIB m REQUIRED)

# One library per floor, each linking only the floors below it, so an include of a higher floor
# fails to link: core (status, log, rng, numeric helpers) -> io -> sfm -> specular -> pipeline.
# --as-needed keeps OpenCV and Ceres out of binaries that use none of their code (the math
# tests stay OpenCV-free and run under valgrind).
add_link_options(-Wl,--as-needed)

add_library(jm_core STATIC core/status.c core/log.c core/rng.c core/numeric.c)
target_include_directories(jm_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(jm_core PUBLIC ${M_LIB})

# io: files, JSON, PNG, EXR (OpenEXR Core), child processes, video timestamps (libavformat), and the OpenCV shim (the only C++
# that sees OpenCV; --as-needed keeps OpenCV out of binaries that do not call it).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio photo video calib3d)
add_library(jm_io STATIC io/fs.c io/json.c io/image.c io/proc.c io/exr.c io/stream.c io/cv.cpp)
target_include_directories(jm_io PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(jm_io PUBLIC jm_core PkgConfig::JANSSON PkgConfig::PNG OpenEXR::OpenEXRCore PkgConfig::AVFORMAT ${OpenCV_LIBS})

# sfm: cameras, COLMAP models and driver, plane, alignment.
add_library(jm_sfm STATIC sfm/camera.c sfm/colmap_model.c sfm/colmap_run.c sfm/plane.c sfm/align.c sfm/klt.c sfm/localise.c sfm/guided.c sfm/colmap_db.c sfm/check.c)
target_link_libraries(jm_sfm PUBLIC jm_io PkgConfig::LAPACKE PkgConfig::SQLITE3)

# specular: conics, quadrics, tracks, prediction, detection, refinement (the only code that sees Ceres).
find_package(Ceres 2.1 REQUIRED)
add_library(jm_specular STATIC specular/conic.c specular/quadric.c specular/tracks.c specular/predict.c
  specular/detect.c specular/detect_opts.c specular/split.c specular/lsq.cpp specular/refine.c specular/state.c specular/diffuse.c specular/glow.c specular/segment.c)
target_link_libraries(jm_specular PUBLIC jm_sfm Ceres::ceres)

# pipeline: configuration, stage runner, workspaces, stages, report, eval.
add_library(jm_pipeline STATIC
  pipeline/config.c pipeline/runner.c pipeline/workspace.c pipeline/wsguard.c pipeline/lightsfile.c pipeline/planefile.c pipeline/diffusefile.c pipeline/info.c pipeline/parallel.c
  pipeline/stages.c pipeline/frames.c pipeline/frames_select.c pipeline/stage_sfm.c pipeline/stage_detect.c pipeline/scene.c
  pipeline/stage_tracks.c pipeline/stage_quadrics.c pipeline/stage_predict.c pipeline/stage_export.c pipeline/report.c pipeline/clean.c
  pipeline/eval.c pipeline/eval_masks.c pipeline/export_dense.c)
target_link_libraries(jm_pipeline PUBLIC jm_specular PkgConfig::INIH PkgConfig::XXHASH OpenMP::OpenMP_C)

add_executable(jolimas pipeline/main.c)
target_link_libraries(jolimas PRIVATE jm_pipeline)

# Synthetic captures with ground truth (tests, benchmarks, the bundled sample).
add_library(jm_synthlib STATIC tests/synth_scene.c)
target_include_directories(jm_synthlib PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(jm_synthlib PUBLIC jm_specular OpenMP::OpenMP_C)
add_executable(jm_synth tests/jm_synth.c)
target_link_libraries(jm_synth PRIVATE jm_synthlib)

# Benchmarks (not part of the test run): make bench
add_executable(bench_detect bench/bench_detect.c)
target_link_libraries(bench_detect PRIVATE jm_pipeline jm_synthlib)
add_executable(bench_pipeline bench/bench_pipeline.c)
target_link_libraries(bench_pipeline PRIVATE jm_synthlib)
target_compile_definitions(bench_pipeline PRIVATE JM_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(bench_pipeline jolimas)
add_executable(bench_localise bench/bench_localise.c)
target_link_libraries(bench_localise PRIVATE jm_pipeline)
add_executable(bench_synth bench/bench_synth.c)
target_link_libraries(bench_synth PRIVATE jm_synthlib)
add_executable(bench_diffuse bench/bench_diffuse.c)
target_include_directories(bench_diffuse PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(bench_diffuse PRIVATE jm_specular)
add_executable(bench_quadrics bench/bench_quadrics.c)
target_include_directories(bench_quadrics PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(bench_quadrics PRIVATE jm_specular)

# Fuzz harnesses for every parser we own (make fuzz).
if(JM_FUZZ)
  foreach(f colmap_text colmap_bin config json)
    add_executable(fuzz_${f} tests/fuzz/fuzz_${f}.c)
    target_link_libraries(fuzz_${f} PRIVATE jm_pipeline)
    target_link_options(fuzz_${f} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# Tests: one executable per module, run by ctest.
enable_testing()
function(jm_test name lib)
  add_executable(${name} tests/${name}.c ${ARGN})
  target_link_libraries(${name} PRIVATE ${lib} PkgConfig::CMOCKA PkgConfig::XXHASH)
  target_compile_definitions(${name} PRIVATE JM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    JM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()
add_test(NAME layers COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/check_layers.sh)
jm_test(test_fs jm_io)
jm_test(test_modules jm_pipeline)
jm_test(test_colmap_run jm_sfm)
jm_test(test_config jm_pipeline)
jm_test(test_runner jm_pipeline)
jm_test(test_cli jm_pipeline)
jm_test(test_conic jm_specular)
jm_test(test_quadric jm_specular)
jm_test(test_camera jm_sfm)
jm_test(test_plane jm_sfm)
jm_test(test_colmap_model jm_sfm)
jm_test(test_tracks jm_specular)
jm_test(test_state jm_specular)
jm_test(test_diffuse jm_specular)
jm_test(test_glow jm_specular)
jm_test(test_refine jm_specular)
jm_test(test_segment jm_specular)
jm_test(test_detect jm_pipeline)
jm_test(test_eval jm_pipeline)
jm_test(test_exr jm_io)
jm_test(test_image jm_io)
jm_test(test_e2e jm_synthlib)
add_dependencies(test_e2e jolimas)
set_tests_properties(test_e2e PROPERTIES TIMEOUT 900)
jm_test(test_everyframe jm_synthlib)
add_dependencies(test_everyframe jolimas)
set_tests_properties(test_everyframe PROPERTIES TIMEOUT 900)
jm_test(test_badinput jm_io)
add_dependencies(test_badinput jolimas)
jm_test(test_video jm_io)
add_dependencies(test_video jolimas)
jm_test(test_synth jm_synthlib)
jm_test(test_resume jm_synthlib)
add_dependencies(test_resume jolimas)
jm_test(test_colmap_masks jm_synthlib)
add_dependencies(test_colmap_masks jolimas)
jm_test(test_workspace jm_synthlib)
add_dependencies(test_workspace jolimas)
set_tests_properties(test_workspace PROPERTIES TIMEOUT 600)
jm_test(test_sfm_check jm_sfm)
jm_test(test_periodic "jm_synthlib;jm_pipeline")
add_dependencies(test_periodic jolimas)
set_tests_properties(test_periodic PROPERTIES TIMEOUT 1500)
jm_test(test_devdata jm_pipeline)
add_dependencies(test_devdata jolimas)
set_tests_properties(test_devdata PROPERTIES TIMEOUT 1800)
add_dependencies(test_cli jolimas)
