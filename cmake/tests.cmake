# Every Catch2 test case becomes its own CTest test, so `ctest -j2` spreads them over the cores.
include(Catch)
catch_discover_tests(tuv_tests WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
