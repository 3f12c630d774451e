# The layer rule: a file may include headers of its own layer and of the layers below it, never
# of a layer above. Run by the build (target tuv_layers, which every library depends on) over
# host/, solvers/ and cli/; `-DFILES=a.cpp|b.hpp` checks only those files (the test of the rule).
#   0 core          host/core
#   1 runtime, io   host/runtime, host/io
#   2 algorithms    host/masks, warp, texture, extend, optimize, relocate, metrics, synth, viz, nn, networks; solvers
#   3 orchestrator  host/orchestrator, host/bench
#   4 pipeline      host/pipeline
#   5 cli           cli
set(TUV_LAYER_core 0)
set(TUV_LAYER_runtime 1)
set(TUV_LAYER_io 1)
foreach(m masks warp texture extend optimize relocate metrics synth viz nn networks solvers)
  set(TUV_LAYER_${m} 2)
endforeach()
set(TUV_LAYER_orchestrator 3)
set(TUV_LAYER_bench 3)
set(TUV_LAYER_pipeline 4)
set(TUV_LAYER_cli 5)

# The module a path names: host/<module>/..., solvers/..., cli/...
function(tuv_module_of path out)
  if(path MATCHES "(^|/)host/([a-z_]+)/")
    set(${out} ${CMAKE_MATCH_2} PARENT_SCOPE)
  elseif(path MATCHES "(^|/)(solvers|cli)/")
    set(${out} ${CMAKE_MATCH_2} PARENT_SCOPE)
  else()
    set(${out} "" PARENT_SCOPE)
  endif()
endfunction()

if(FILES)
  string(REPLACE "|" ";" files "${FILES}")
else()
  file(GLOB_RECURSE files ${ROOT}/host/*.cpp ${ROOT}/host/*.hpp ${ROOT}/solvers/*.cpp ${ROOT}/solvers/*.hpp
       ${ROOT}/cli/*.cpp ${ROOT}/cli/*.hpp)
endif()
set(errors "")
foreach(f ${files})
  file(RELATIVE_PATH rel ${ROOT} ${f})
  tuv_module_of(${rel} own)
  if(NOT DEFINED TUV_LAYER_${own})
    string(APPEND errors "\n  ${rel}: module '${own}' is in no layer (add it to cmake/check_layers.cmake)")
    continue()
  endif()
  file(STRINGS ${f} includes REGEX "^#include \"")
  foreach(line ${includes})
    string(REGEX REPLACE "^#include \"([^\"]+)\".*" "\\1" header "${line}")
    tuv_module_of(${header} target)
    if(target STREQUAL "" OR NOT DEFINED TUV_LAYER_${target})
      continue()
    endif()
    if(TUV_LAYER_${target} GREATER TUV_LAYER_${own})
      string(APPEND errors "\n  ${rel} includes ${header}: ${own} (layer ${TUV_LAYER_${own}}) may not use ${target} (layer ${TUV_LAYER_${target}})")
    endif()
  endforeach()
endforeach()
if(errors)
  message(FATAL_ERROR "include that runs up a layer (docs/ARCHITECTURE.md, \"Layers\"):${errors}")
endif()
if(STAMP)
  file(WRITE ${STAMP} "layers ok\n")
endif()
