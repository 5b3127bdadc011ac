# The web viewer and client in headless Chromium against a real `veneer serve` (tests/js/viewer_test.mjs).
execute_process(COMMAND "${NODE}" "${SOURCE_DIR}/tests/js/viewer_test.mjs"
    --veneer "${VENEER}" --lod-hash "${LOD_HASH}" --out "${OUT}"
    "${SOURCE_DIR}/tests/data/models/sofa_03/sofa_03_1k.gltf"
    "${SOURCE_DIR}/tests/data/models/painted_wooden_stool/painted_wooden_stool_1k.gltf"
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the web viewer test failed (screenshots in ${OUT})")
endif()
