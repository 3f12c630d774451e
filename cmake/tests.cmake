# Every Catch2 test case becomes its own CTest test, so `ctest -j2` spreads them over the cores.
include(Catch)
# --warn NoTests: a CTest test whose name selects no Catch2 test fails instead of passing empty
# (CTest splits names at ';', so such a name once ran nothing and passed).
catch_discover_tests(tuv_tests WORKING_DIRECTORY ${CMAKE_BINARY_DIR} EXTRA_ARGS --warn NoTests)

# The layer rule (cmake/check_layers.cmake), on fixtures: an upward include is refused, naming
# the file and both layers; a same-layer and a downward include pass.
set(TUV_LAYER_FIXTURES ${CMAKE_SOURCE_DIR}/tests/data/layers)
add_test(NAME layer_rule.upward_include_fails_the_build
  COMMAND ${CMAKE_COMMAND} -DROOT=${TUV_LAYER_FIXTURES} -DFILES=${TUV_LAYER_FIXTURES}/host/core/upward_include.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layer_rule.upward_include_fails_the_build PROPERTIES
  PASS_REGULAR_EXPRESSION "host/core/upward_include.hpp includes host/pipeline/run_pipeline.hpp: core \\(layer 0\\) may not use pipeline \\(layer 4\\)")
add_test(NAME layer_rule.same_or_lower_layer_includes_pass
  COMMAND ${CMAKE_COMMAND} -DROOT=${TUV_LAYER_FIXTURES}
          -DFILES=${TUV_LAYER_FIXTURES}/host/relocate/sideways_include.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake)
