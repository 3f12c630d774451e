cmake_minimum_required(VERSION 3.18)
project(TemporalUV VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Executables land at the top of the build folder: build/tuv, build/tuv_tests, ...
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# libFuzzer harnesses of the file readers (tests/fuzz, tests/fuzz/run_fuzz.sh): a build of its
# own, with clang, where every library carries AddressSanitizer, UBSan and libFuzzer's coverage.
option(TUV_FUZZ "build the file readers' libFuzzer harnesses (tests/fuzz; clang only)" OFF)
if(TUV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TUV_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-15), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Before any target: the flags reach every library the harnesses link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video dnn)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLBlast REQUIRED)
find_package(Catch2 REQUIRED)

# --- kernels/*.cl embedded into the binary at build time ---------------------
file(GLOB TUV_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/kernels/*.cl)
set(TUV_EMBEDDED ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
# One command-line argument: the list joined with '|' (a ';' would split it).
string(REPLACE ";" "|" TUV_KERNEL_LIST "${TUV_KERNEL_SOURCES}")
add_custom_command(
  OUTPUT ${TUV_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TUV_EMBEDDED} "-DSOURCES=${TUV_KERNEL_LIST}"
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${TUV_KERNEL_SOURCES} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)

# --- Python files embedded the same way, so an installed `tuv` needs no source tree ---------
# tuv_embed_text(OUT SOURCE FUNCTION): OUT defines `const char* FUNCTION()`, SOURCE's text.
function(tuv_embed_text out source function)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DSOURCE=${source} -DFUNCTION=${function}
            -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    DEPENDS ${source} ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    COMMENT "Embedding ${source}"
    VERBATIM)
endfunction()
# The DensePose dump reader (host/io), and tuv bench's PyTorch baselines (host/bench).
set(TUV_EMBEDDED_READER ${CMAKE_BINARY_DIR}/generated/embedded_densepose_reader.cpp)
tuv_embed_text(${TUV_EMBEDDED_READER} ${CMAKE_SOURCE_DIR}/host/io/densepose_dump.py densePoseReaderSource)
set(TUV_EMBEDDED_BASELINES ${CMAKE_BINARY_DIR}/generated/embedded_uvopt_torch.cpp
    ${CMAKE_BINARY_DIR}/generated/embedded_conv_torch.cpp)
tuv_embed_text(${CMAKE_BINARY_DIR}/generated/embedded_uvopt_torch.cpp ${CMAKE_SOURCE_DIR}/host/bench/uvopt_torch.py
               uvoptTorchSource)
tuv_embed_text(${CMAKE_BINARY_DIR}/generated/embedded_conv_torch.cpp ${CMAKE_SOURCE_DIR}/host/bench/conv_torch.py
               convTorchSource)

# --- the layers, each its own library (docs/ARCHITECTURE.md) -----------------
# A library links only the layers below it, and the build checks that no file includes a
# header of a layer above its own (cmake/check_layers.cmake).
set(TUV_LAYER_STAMP ${CMAKE_BINARY_DIR}/generated/layers.ok)
file(GLOB_RECURSE TUV_LAYERED_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/host/*.?pp ${CMAKE_SOURCE_DIR}/solvers/*.?pp ${CMAKE_SOURCE_DIR}/cli/*.?pp)
add_custom_command(
  OUTPUT ${TUV_LAYER_STAMP}
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -DSTAMP=${TUV_LAYER_STAMP}
          -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  DEPENDS ${TUV_LAYERED_SOURCES} ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  COMMENT "Checking the layer rule"
  VERBATIM)
add_custom_target(tuv_layers DEPENDS ${TUV_LAYER_STAMP})

# tuv_library(NAME DIRS... [LINKS ...]): the .cpp files of those folders as one static library.
function(tuv_library name)
  cmake_parse_arguments(ARG "" "" "DIRS;LINKS;EXTRA" ${ARGN})
  set(sources ${ARG_EXTRA})
  foreach(dir ${ARG_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
    list(APPEND sources ${dir_sources})
  endforeach()
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_LINKS})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  add_dependencies(${name} tuv_layers)
endfunction()

tuv_library(tuv_core DIRS host/core LINKS opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(tuv_core PUBLIC
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS
  CL_TARGET_OPENCL_VERSION=120)
tuv_library(tuv_runtime DIRS host/runtime EXTRA ${TUV_EMBEDDED} LINKS tuv_core OpenCL::OpenCL)
tuv_library(tuv_io DIRS host/io EXTRA ${TUV_EMBEDDED_READER} LINKS tuv_core opencv_imgproc opencv_imgcodecs opencv_videoio ZLIB::ZLIB)
tuv_library(tuv_algorithms
  DIRS host/masks host/warp host/texture host/extend host/optimize host/relocate host/metrics host/synth host/viz host/nn host/networks solvers
  LINKS tuv_runtime tuv_io Ceres::ceres clblast opencv_video opencv_dnn)
tuv_library(tuv_orchestrator DIRS host/orchestrator LINKS tuv_runtime)
# Host code that repeats a kernel's float arithmetic bit for bit (the kernels build with
# FP_CONTRACT OFF): no fused multiply-adds, on any target or compiler default.
set_source_files_properties(host/warp/sparse_splat.cpp host/metrics/metrics.cpp host/texture/texture.cpp
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
tuv_library(tuv_bench DIRS host/bench EXTRA ${TUV_EMBEDDED_BASELINES} LINKS tuv_algorithms)
tuv_library(tuv_pipeline DIRS host/pipeline host/pipeline/stages LINKS tuv_algorithms tuv_orchestrator)
# cli/main.cpp is the program; the commands and their flags are a library, so the tests can
# parse flags in-process.
file(GLOB TUV_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/cmd_*.cpp ${CMAKE_SOURCE_DIR}/cli/flags.cpp)
tuv_library(tuv_cli EXTRA ${TUV_CLI_SOURCES} LINKS tuv_pipeline tuv_bench CLI11::CLI11)

add_executable(tuv ${CMAKE_SOURCE_DIR}/cli/main.cpp)
target_link_libraries(tuv PRIVATE tuv_cli)

# --- kernel test support ---------------------------------------------------------
# What the kernel tests and benchmarks share (tests/support): inputs, the device fixture, and
# one descriptor per kernel family.
file(GLOB TUV_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/support/*.cpp)
add_library(tuv_test_support STATIC ${TUV_TEST_SUPPORT_SOURCES})
target_link_libraries(tuv_test_support PUBLIC tuv_bench)
target_include_directories(tuv_test_support PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(tuv_test_support PRIVATE -Wall -Wextra)

# --- tests ------------------------------------------------------------------
enable_testing()
# tests/<module>/test_<what>.cpp, one folder per module of host/ (and cli, bench), beside the shared
# tests/main.cpp and tests/helpers.cpp.
file(GLOB TUV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*.cpp ${CMAKE_SOURCE_DIR}/tests/*/test_*.cpp)
add_executable(tuv_tests ${TUV_TEST_SOURCES})
target_link_libraries(tuv_tests PRIVATE tuv_cli tuv_test_support Catch2::Catch2)
target_include_directories(tuv_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(tuv_tests PRIVATE
  TUV_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TUV_BINARY="${CMAKE_BINARY_DIR}/tuv")
add_dependencies(tuv_tests tuv)
# The fuzz build registers only its own tests (tests/fuzz/fuzz.cmake): it builds no tuv_tests.
if(NOT TUV_FUZZ)
  include(${CMAKE_SOURCE_DIR}/cmake/tests.cmake)
endif()

if(TUV_FUZZ)
  include(${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz.cmake)
endif()
