# The CLI turns a broken file into one line on stderr naming the file, and a non-zero exit.
file(MAKE_DIRECTORY "${OUT}")
file(WRITE "${OUT}/truncated.glb" "glTF")
file(WRITE "${OUT}/bad.gltf" "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [")
file(WRITE "${OUT}/nan.obj" "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
foreach(f truncated.glb bad.gltf nan.obj does-not-exist.glb)
  execute_process(COMMAND "${VENEER}" inspect "${OUT}/${f}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0)
    message(FATAL_ERROR "veneer inspect ${f} succeeded on a broken file")
  endif()
  string(STRIP "${err}" err)
  string(FIND "${err}" "\n" nl)
  string(FIND "${err}" "${f}" named)
  if(NOT nl EQUAL -1 OR named EQUAL -1)
    message(FATAL_ERROR "veneer inspect ${f}: expected one line naming the file, got: ${err}")
  endif()
  message(STATUS "${f}: ${err}")
endforeach()
execute_process(COMMAND "${VENEER}" nosuchcommand RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
if(NOT rc EQUAL 2)
  message(FATAL_ERROR "an unknown command should exit 2, got ${rc}")
endif()

# simplify's --drop-parts-below: a bad value or a use it cannot serve exits 2 with one line; asked
# for, it deletes the small one of two tetrahedra to reach four faces
file(WRITE "${OUT}/two-tetrahedra.obj"
  "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 3 3 3\nv 3.01 3 3\nv 3 3.01 3\nv 3 3 3.01\n"
  "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\nf 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n")
# so does a target that is not a whole count or a fraction in (0,1], and a NaN or infinite option
foreach(bad "--faces;4;--drop-parts-below;-1" "--faces;4;--drop-parts-below;x" "--levels;50%;--drop-parts-below;0.02"
            "--faces;4;--paper;--drop-parts-below;0.02"
            "--faces;0" "--faces;-5" "--faces;2.5" "--faces;1e20" "--ratio;nan" "--ratio;0" "--ratio;1.5"
            "--ratio;0.5;--lambda;nan" "--ratio;0.5;--alpha;inf" "--ratio;0.5;--max-normal-angle;0"
            "--levels;nan" "--levels;50%,1e30" "--levels;2.5"
            "--faces;4;--crease;200" "--faces;4;--crease;-1" "--faces;4;--crease;nan" "--faces;4;--paper;--crease;5"
            "--faces;4;--paper;--keep-normals" "--faces;4;--paper;--keep-positions" "--faces;4;--distance-weight;-1"
            "--faces;4;--distance-weight;inf" "--faces;4;--texture-shape-exponent;-1"
            "--faces;4;--texture-shape-exponent;9" "--faces;4;--texture-shape-exponent;nan"
            "--faces;4;--placement;middle" "--faces;4;--paper;--placement;endpoint")
  execute_process(COMMAND "${VENEER}" simplify "${OUT}/two-tetrahedra.obj" "${OUT}/out.glb" ${bad}
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  string(STRIP "${err}" err)
  string(FIND "${err}" "\n" nl)
  if(NOT rc EQUAL 2 OR NOT nl EQUAL -1 OR err STREQUAL "")
    message(FATAL_ERROR "veneer simplify ${bad}: expected exit 2 and one line, got ${rc}: ${err}")
  endif()
  message(STATUS "simplify ${bad}: ${err}")
endforeach()
# veneer simplify IN OUT ARGS... --json, which must exit 0; its JSON summary in ${var}
function(simplify_json var in out)
  execute_process(COMMAND "${VENEER}" simplify "${in}" "${out}" ${ARGN} --json
                  RESULT_VARIABLE rc OUTPUT_VARIABLE json ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "veneer simplify ${in} ${ARGN} failed (${rc}): ${err}")
  endif()
  set(${var} "${json}" PARENT_SCOPE)
endfunction()
simplify_json(kept "${OUT}/two-tetrahedra.obj" "${OUT}/out.glb" --faces 4)
simplify_json(dropped "${OUT}/two-tetrahedra.obj" "${OUT}/out.glb" --faces 4 --drop-parts-below 0.02)
string(JSON kept_faces GET "${kept}" faces_out)
string(JSON dropped_faces GET "${dropped}" faces_out)
string(JSON dropped_parts GET "${dropped}" parts_dropped)
if(NOT kept_faces EQUAL 8 OR NOT dropped_faces EQUAL 4 OR NOT dropped_parts EQUAL 1)
  message(FATAL_ERROR "expected 8 faces kept by default and 4 (one part deleted) when asked, got ${kept_faces} and ${dropped_faces} (${dropped_parts} parts)")
endif()
# the missed target says which option value reaches it: the small tetrahedron (0.0033 of the
# diagonal) holds the four faces missing; the text summary says so too, and the value works
string(JSON hint_below GET "${kept}" drop_parts_hint below)
string(JSON hint_parts GET "${kept}" drop_parts_hint parts)
string(JSON hint_faces GET "${kept}" drop_parts_hint faces)
if(NOT hint_parts EQUAL 1 OR NOT hint_faces EQUAL 4 OR hint_below LESS 0.0033 OR hint_below GREATER 0.005)
  message(FATAL_ERROR "expected a hint naming one part of 4 faces under about 0.004, got ${hint_parts} ${hint_faces} ${hint_below}")
endif()
string(JSON met_hint TYPE "${dropped}" drop_parts_hint)
if(NOT met_hint STREQUAL "NULL")
  message(FATAL_ERROR "a met target should carry no hint, got ${met_hint}")
endif()
execute_process(COMMAND "${VENEER}" simplify "${OUT}/two-tetrahedra.obj" "${OUT}/out.glb" --faces 4
                RESULT_VARIABLE rc OUTPUT_VARIABLE summary ERROR_QUIET)
string(REGEX MATCH "--drop-parts-below ([0-9.e+-]+) lets decimation delete it whole" said "${summary}")
set(said_below "${CMAKE_MATCH_1}")
if(NOT rc EQUAL 0 OR said STREQUAL "" OR said_below LESS 0.0033 OR said_below GREATER 0.005)
  message(FATAL_ERROR "the summary should name --drop-parts-below about 0.004, got: ${summary}")
endif()
execute_process(COMMAND "${VENEER}" simplify "${OUT}/two-tetrahedra.obj" "${OUT}/out.glb" --faces 4 --drop-parts-below "${said_below}" --json
                RESULT_VARIABLE rc OUTPUT_VARIABLE hinted ERROR_QUIET)
string(JSON hinted_faces GET "${hinted}" faces_out)
if(NOT rc EQUAL 0 OR NOT hinted_faces EQUAL 4)
  message(FATAL_ERROR "the hinted --drop-parts-below ${said_below} should reach 4 faces, got ${rc} ${hinted_faces}")
endif()

# default mode takes the normals again from the input (hard edges where the stool's rounded seat
# edges were collapsed); --keep-normals keeps the interpolated ones, wedge for wedge
set(stool "${DATA}/models/painted_wooden_stool/painted_wooden_stool_1k.gltf")
simplify_json(refit "${stool}" "${OUT}/stool.glb" --faces 121)
simplify_json(kept "${stool}" "${OUT}/stool-kept.glb" --faces 121 --keep-normals)
string(JSON refit_on GET "${refit}" normals_refit)
string(JSON refit_added GET "${refit}" wedges_added)
string(JSON refit_wedges GET "${refit}" wedges_out)
string(JSON refit_faces GET "${refit}" faces_out)
string(JSON kept_on GET "${kept}" normals_refit)
string(JSON kept_added GET "${kept}" wedges_added)
string(JSON kept_wedges GET "${kept}" wedges_out)
string(JSON kept_faces GET "${kept}" faces_out)
math(EXPR expect_wedges "${kept_wedges} + ${refit_added}")
if(NOT refit_on OR refit_added LESS 1 OR kept_on OR NOT kept_added EQUAL 0 OR NOT refit_wedges EQUAL expect_wedges
   OR NOT refit_faces EQUAL kept_faces)
  message(FATAL_ERROR "stool at 121 faces: expected the refit to add wedges to the same decimation and --keep-normals "
                      "to add none, got ${refit_on} +${refit_added} (${refit_wedges} wedges, ${refit_faces} faces) and "
                      "${kept_on} +${kept_added} (${kept_wedges} wedges, ${kept_faces} faces)")
endif()

# default mode also fits the positions to the input's surface first; --keep-positions keeps the
# decimator's
simplify_json(still "${stool}" "${OUT}/stool-still.glb" --faces 121 --keep-positions)
string(JSON fit_on GET "${refit}" positions_fit)
string(JSON fit_moves GET "${refit}" fit_moves)
string(JSON still_on GET "${still}" positions_fit)
string(JSON still_moves GET "${still}" fit_moves)
string(JSON still_faces GET "${still}" faces_out)
if(NOT fit_on OR fit_moves LESS 1 OR still_on OR NOT still_moves EQUAL 0 OR NOT still_faces EQUAL refit_faces)
  message(FATAL_ERROR "stool at 121 faces: expected the fit to move vertices and --keep-positions to move none, got "
                      "${fit_on} ${fit_moves} and ${still_on} ${still_moves}")
endif()

# the summary counts the collapses taken, with or without the collapse log: each removes two
# faces, or one on the border
file(WRITE "${OUT}/grid.obj" "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nv 3 1 0\nv 0 2 0\nv 1 2 0\nv 2 2 0\nv 3 2 0\nv 0 3 0\nv 1 3 0\nv 2 3 0\nv 3 3 0\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 5 6 10\nf 5 10 9\nf 6 7 11\nf 6 11 10\nf 7 8 12\nf 7 12 11\nf 9 10 14\nf 9 14 13\nf 10 11 15\nf 10 15 14\nf 11 12 16\nf 11 16 15\n")
execute_process(COMMAND "${VENEER}" simplify "${OUT}/grid.obj" "${OUT}/grid.glb" --faces 10 --json
                RESULT_VARIABLE rc OUTPUT_VARIABLE grid ERROR_QUIET)
string(JSON grid_in GET "${grid}" faces_in)
string(JSON grid_out GET "${grid}" faces_out)
string(JSON grid_collapses GET "${grid}" collapses)
math(EXPR grid_removed "${grid_in} - ${grid_out}")
math(EXPR grid_twice "2 * ${grid_collapses}")
if(NOT rc EQUAL 0 OR grid_collapses EQUAL 0 OR grid_twice LESS grid_removed OR grid_collapses GREATER grid_removed)
  message(FATAL_ERROR "simplify of a grid: expected between removed faces / 2 and removed faces collapses, got ${grid_collapses} for ${grid_in} -> ${grid_out}")
endif()

# writing over the input is refused before anything is written: the original stays as it was
file(COPY "${OUT}/two-tetrahedra.obj" DESTINATION "${OUT}/keep")
file(SHA256 "${OUT}/keep/two-tetrahedra.obj" before)
foreach(cmd "simplify;--ratio;0.5" "convert")
  execute_process(COMMAND "${VENEER}" ${cmd} "${OUT}/keep/two-tetrahedra.obj" "${OUT}/keep/../keep/two-tetrahedra.obj"
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  file(SHA256 "${OUT}/keep/two-tetrahedra.obj" after)
  string(FIND "${err}" "is the input" named)
  if(NOT rc EQUAL 2 OR named EQUAL -1 OR NOT before STREQUAL after)
    message(FATAL_ERROR "veneer ${cmd} IN IN: expected exit 2, a message and the input untouched, got ${rc}: ${err}")
  endif()
endforeach()

# serve's and build's counts are whole numbers in range
foreach(bad "serve;--store;${OUT}/store;--port;nan" "serve;--store;${OUT}/store;--queue;1e30"
            "serve;--store;${OUT}/store;--threads;2.5" "build;${OUT}/two-tetrahedra.obj;--store;${OUT}/store;--base-faces;1e30"
            "build;${OUT}/two-tetrahedra.obj;--store;${OUT}/store;--placement;middle"
            "build;${OUT}/two-tetrahedra.obj;--store;${OUT}/store;--paper;--placement;endpoint"
            "report;${OUT}/two-tetrahedra.obj;--out;${OUT}/report;--placement;middle")
  execute_process(COMMAND "${VENEER}" ${bad} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 2)
    message(FATAL_ERROR "veneer ${bad}: expected exit 2, got ${rc}: ${err}")
  endif()
endforeach()

# build --placement endpoint: a model of its own, whose options say so
file(REMOVE_RECURSE "${OUT}/placement-store")
foreach(p optimal endpoint)
  execute_process(COMMAND "${VENEER}" build "${DATA}/models/spot/spot_triangulated.obj" --store "${OUT}/placement-store"
                  --placement ${p} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "veneer build --placement ${p} failed (${rc}): ${err}")
  endif()
endforeach()
file(GLOB infos "${OUT}/placement-store/models/*/info.json")
set(endpoint_builds 0)
foreach(f ${infos})
  file(READ "${f}" info)
  string(JSON options GET "${info}" options)
  if(options MATCHES ";placement=endpoint$")
    math(EXPR endpoint_builds "${endpoint_builds} + 1")
  endif()
endforeach()
list(LENGTH infos n_infos)
if(NOT n_infos EQUAL 2 OR NOT endpoint_builds EQUAL 1)
  message(FATAL_ERROR "expected two models, one built with placement=endpoint, got ${n_infos} and ${endpoint_builds}")
endif()
