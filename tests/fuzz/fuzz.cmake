# The readers' libFuzzer harnesses (TUV_FUZZ=ON; tests/fuzz/run_fuzz.sh builds and runs them).
# Each is tests/fuzz/fuzz_<reader>.cpp, linked to the lowest layer that holds its reader.
set(TUV_FUZZ_HARNESSES
  "iuv_png:tuv_io"
  "npy:tuv_io"
  "flo:tuv_io|opencv_video"  # cv::readOpticalFlow lives in opencv_video
  "atlas:tuv_algorithms"
  "checkpoint:tuv_algorithms"
  "run_config:tuv_fuzz_pipeline")

# tuv_pipeline without run_pipeline.cpp and the stages, which the config reader does not use.
file(GLOB TUV_FUZZ_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/pipeline/*.cpp)
list(REMOVE_ITEM TUV_FUZZ_PIPELINE_SOURCES ${CMAKE_SOURCE_DIR}/host/pipeline/run_pipeline.cpp)
add_library(tuv_fuzz_pipeline STATIC ${TUV_FUZZ_PIPELINE_SOURCES})
target_link_libraries(tuv_fuzz_pipeline PUBLIC tuv_algorithms tuv_orchestrator)
add_custom_target(tuv_fuzz)
foreach(entry ${TUV_FUZZ_HARNESSES})
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 reader)
  list(GET parts 1 links)
  string(REPLACE "|" ";" links "${links}")
  add_executable(fuzz_${reader} ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_${reader}.cpp)
  target_link_libraries(fuzz_${reader} PRIVATE ${links})
  target_include_directories(fuzz_${reader} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  add_dependencies(tuv_fuzz fuzz_${reader})
endforeach()

# The inputs a harness once crashed on (tests/data/fuzz/<reader>/, also read by the Catch2 suite,
# tests/io/test_fuzz_regressions.cpp), replayed under the sanitizers: `ctest --test-dir build-fuzz`.
# Some crashes (an unaligned load) are undefined behaviour that only the sanitizers see.
foreach(entry ${TUV_FUZZ_HARNESSES})
  string(REGEX REPLACE ":.*" "" reader "${entry}")
  file(GLOB inputs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/data/fuzz/${reader}/*)
  if(inputs)
    add_test(NAME fuzz_regressions.${reader} COMMAND fuzz_${reader} -rss_limit_mb=2048 -malloc_limit_mb=2048 ${inputs})
  endif()
endforeach()
