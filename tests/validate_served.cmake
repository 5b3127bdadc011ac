# Runs the HTTP round-trip test (which saves every lod.glb it fetched), then the Khronos glTF
# validator over those files: what the server hands to e-commerce backends must be valid glTF.
file(REMOVE_RECURSE "${OUT}")
set(ENV{VENEER_SERVED_LODS_DIR} "${OUT}")
execute_process(COMMAND "${SERVER_TESTS}" --gtest_filter=Http.UploadBuildStreamAndRebuildEqualsLodGlb RESULT_VARIABLE rc
                OUTPUT_VARIABLE log ERROR_VARIABLE log)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the HTTP round trip failed:\n${log}")
endif()
file(GLOB files "${OUT}/*.glb")
list(LENGTH files n)
if(n LESS 5)
  message(FATAL_ERROR "expected served GLBs in ${OUT}, found ${n}")
endif()
execute_process(COMMAND "${NODE}" "${SOURCE_DIR}/tests/js/validate_gltf.mjs" ${files} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the glTF validator reported errors in served GLBs")
endif()
message(STATUS "${n} served GLBs pass the validator")
