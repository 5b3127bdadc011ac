# tests/bench/peer_plot.mjs draws one panel per model of a peer table and one mark per result it
# can place (failed runs and the ratio-1 round trip left out), and refuses a file with no table.
file(MAKE_DIRECTORY "${OUT}")
file(WRITE "${OUT}/peers.md" "# Peer comparison bench

## Results

| model | ratio | method | faces in | target | faces out | seconds | RMS unlit | RMS lit |
|---|---:|---|---:|---:|---:|---:|---:|---:|
| Chair | 1 | ply_bridge round trip, no decimation | 1000 | 1000 | 1000 | - | 0.000 | 0.254 |
| Chair | 0.5 | gltfpack -si R -noq | 1000 | 500 | 498 | 0.2 | 1.500 | 1.600 |
| Chair | 0.5 | veneer | 1000 | 500 | 500 | 0.1 | 1.200 | 1.300 |
| Chair | 0.5 | veneer --faces 498 (matched) | 1000 | 498 | 498 | 0.1 | 1.210 | 1.310 |
| Chair | 0.2 | MeshLab QECD (with texture) | 1000 | 200 | - | - | failed: timed out | - |
| Chair | 0.2 | veneer | 1000 | 200 | 200 | 0.1 | 3.000 | 3.100 |
| Sofa | 0.5 | OpenMesh ModQuadric (split seams) | 400 | 200 | 199 | 0.1 | 9.000 | 9.500 |
| Sofa | 0.5 | veneer --paper | 400 | 200 | 230 | 0.1 | 2.000 | 2.500 |
| Sofa | 0.5 | veneer | 400 | 200 | 200 | 0.1 | 1.000 | 1.100 |

## Verdict
")
foreach(mode unlit lit)
  set(flag "")
  if(mode STREQUAL "lit")
    set(flag "--lit")
  endif()
  execute_process(COMMAND "${NODE}" "${SOURCE_DIR}/tests/bench/peer_plot.mjs" "${OUT}/peers.md" "${OUT}/peers-${mode}.svg" ${flag}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE log ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "peer_plot ${mode} failed (${rc}): ${err}")
  endif()
  file(READ "${OUT}/peers-${mode}.svg" svg)
  string(REGEX MATCHALL "<title>[^<]*</title>" marks "${svg}")
  list(LENGTH marks n)
  string(FIND "${svg}" ">Chair</text>" chair)
  string(FIND "${svg}" ">Sofa</text>" sofa)
  string(FIND "${svg}" "<polyline" line)
  if(NOT n EQUAL 7 OR chair EQUAL -1 OR sofa EQUAL -1 OR line EQUAL -1)
    message(FATAL_ERROR "peer_plot ${mode}: expected 7 marks, panels Chair and Sofa and Veneer's line; got ${n} marks: ${log}")
  endif()
endforeach()
# the lit chart reads the lit column
file(READ "${OUT}/peers-lit.svg" lit_svg)
string(FIND "${lit_svg}" "RMS 1.3</title>" lit_value)
if(lit_value EQUAL -1)
  message(FATAL_ERROR "peer_plot --lit did not draw the lit RMS")
endif()
file(WRITE "${OUT}/empty.md" "# nothing here\n")
execute_process(COMMAND "${NODE}" "${SOURCE_DIR}/tests/bench/peer_plot.mjs" "${OUT}/empty.md" "${OUT}/empty.svg"
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(rc EQUAL 0 OR err STREQUAL "")
  message(FATAL_ERROR "peer_plot accepted a file without a results table")
endif()
