cmake_minimum_required(VERSION 3.18)
project(TemporalUV VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Executables land at the top of the build folder: build/tuv, build/tuv_tests, ...
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

find_package(OpenCL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio video dnn)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres REQUIRED)
find_package(Catch2 REQUIRED)
find_package(benchmark REQUIRED)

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

# --- core library: everything but the command line ----------------------------
file(GLOB TUV_HOST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/host/*/*.cpp ${CMAKE_SOURCE_DIR}/solvers/*.cpp)
add_library(tuvcore STATIC ${TUV_HOST_SOURCES} ${TUV_EMBEDDED})
target_include_directories(tuvcore PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(tuvcore PUBLIC
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS
  CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(tuvcore PUBLIC OpenCL::OpenCL ${OpenCV_LIBS} nlohmann_json::nlohmann_json
  Threads::Threads Ceres::ceres)
target_compile_options(tuvcore PRIVATE -Wall -Wextra)

add_executable(tuv ${CMAKE_SOURCE_DIR}/cli/main.cpp)
file(GLOB TUV_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/cmd_*.cpp)
target_sources(tuv PRIVATE ${TUV_CLI_SOURCES})
target_link_libraries(tuv PRIVATE tuvcore CLI11::CLI11)

# --- tests ------------------------------------------------------------------
enable_testing()
file(GLOB TUV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*.cpp)
add_executable(tuv_tests ${TUV_TEST_SOURCES})
target_link_libraries(tuv_tests PRIVATE tuvcore Catch2::Catch2)
target_include_directories(tuv_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(tuv_tests PRIVATE
  TUV_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TUV_BINARY="${CMAKE_BINARY_DIR}/tuv")
add_dependencies(tuv_tests tuv)
include(${CMAKE_SOURCE_DIR}/cmake/tests.cmake)

# --- benchmarks ---------------------------------------------------------------
add_executable(tuv_bench_warp ${CMAKE_SOURCE_DIR}/benchmarks/bench_warp.cpp)
target_link_libraries(tuv_bench_warp PRIVATE tuvcore benchmark::benchmark)
add_executable(tuv_bench_extend ${CMAKE_SOURCE_DIR}/benchmarks/bench_extend.cpp)
target_link_libraries(tuv_bench_extend PRIVATE tuvcore benchmark::benchmark)
target_compile_definitions(tuv_bench_extend PRIVATE TUV_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_executable(tuv_bench_uvopt ${CMAKE_SOURCE_DIR}/benchmarks/bench_uvopt.cpp)
target_link_libraries(tuv_bench_uvopt PRIVATE tuvcore)
target_compile_definitions(tuv_bench_uvopt PRIVATE TUV_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
