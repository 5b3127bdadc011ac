find_package(GTest REQUIRED)
include(GoogleTest)

# The shared model set sits beside the checkout when present; tests that use it skip otherwise.
get_filename_component(VENEER_SHARED_MODELS "${PROJECT_SOURCE_DIR}/../shared/data/models" ABSOLUTE)

find_program(NODE_EXECUTABLE node REQUIRED)

add_library(veneer_test_support STATIC support/mesh_factory.cpp)
target_link_libraries(veneer_test_support PUBLIC veneer_core GTest::gtest PRIVATE PkgConfig::STB ZLIB::ZLIB)
target_compile_definitions(veneer_test_support PUBLIC
  VENEER_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VENEER_SHARED_MODELS_DIR="${VENEER_SHARED_MODELS}"
  VENEER_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output")
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/output")

add_executable(core_tests
  core/import_test.cpp
  core/export_test.cpp
  core/mesh_query_test.cpp
  core/bad_input_test.cpp
  core/link_guard_test.cpp
  core/render_test.cpp
  core/decimate_test.cpp
  core/progressive_test.cpp
  core/zip_test.cpp
  core/preview_test.cpp
  core/texture_contrast_test.cpp
  core/surface_refit_test.cpp
)
target_link_libraries(core_tests PRIVATE veneer_test_support veneer_warnings
  TinyGLTF::TinyGLTF draco::draco PkgConfig::STB PkgConfig::PNG PkgConfig::TURBOJPEG GTest::gtest_main ${CMAKE_DL_LIBS})
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

add_executable(proto_tests
  proto/proto_test.cpp
  core/link_guard_test.cpp   # proto links draco: the binding must still be libtinygltf's
)
target_link_libraries(proto_tests PRIVATE veneer_proto veneer_test_support veneer_warnings
  TinyGLTF::TinyGLTF GTest::gtest_main ${CMAKE_DL_LIBS})
gtest_discover_tests(proto_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The HTTP service: store, build jobs, routes; a real server on 127.0.0.1 and a real client.
add_executable(server_tests
  server/store_test.cpp
  server/http_test.cpp
  server/bad_uploads_test.cpp
  server/fault_test.cpp
)
target_link_libraries(server_tests PRIVATE veneer_server veneer_test_support veneer_warnings GTest::gtest_main)
target_compile_definitions(server_tests PRIVATE VENEER_CLI="$<TARGET_FILE:veneer>")  # kill -9 test
add_dependencies(server_tests veneer)
gtest_discover_tests(server_tests TEST_PREFIX "server." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_test(NAME gltf_validator_accepts_served_lods
  COMMAND ${CMAKE_COMMAND} -DSERVER_TESTS=$<TARGET_FILE:server_tests> -DNODE=${NODE_EXECUTABLE}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/served_lods
    -P ${CMAKE_CURRENT_SOURCE_DIR}/validate_served.cmake)
set_tests_properties(gltf_validator_accepts_served_lods PROPERTIES TIMEOUT 600)

# Exported files must pass the Khronos glTF validator (npm gltf-validator, installed by
# scripts/install-deps into web/node_modules).
add_test(NAME gltf_validator_accepts_exports
  COMMAND ${CMAKE_COMMAND}
    -DVENEER=$<TARGET_FILE:veneer> -DNODE=${NODE_EXECUTABLE}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DSHARED=${VENEER_SHARED_MODELS}
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/validator
    -P ${CMAKE_CURRENT_SOURCE_DIR}/validate_exports.cmake)
set_tests_properties(gltf_validator_accepts_exports PROPERTIES TIMEOUT 600)

add_test(NAME cli_reports_bad_files_in_one_line
  COMMAND ${CMAKE_COMMAND} -DVENEER=$<TARGET_FILE:veneer> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/cli
    -DDATA=${CMAKE_CURRENT_SOURCE_DIR}/data -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors.cmake)

add_test(NAME threejs_loads_exports_in_chromium
  COMMAND ${CMAKE_COMMAND} -DVENEER=$<TARGET_FILE:veneer> -DNODE=${NODE_EXECUTABLE}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/threejs
    -P ${CMAKE_CURRENT_SOURCE_DIR}/three_loads_exports.cmake)
set_tests_properties(threejs_loads_exports_in_chromium PROPERTIES TIMEOUT 300)

# The browser client (web/veneer-client.mjs) and viewer against a real `veneer serve`, in
# headless Chromium: its buffers hash like the C++ reference's (lod_hash) at several levels, and
# the full level looks like the original GLB.
add_executable(lod_hash tools/lod_hash.cpp)
target_link_libraries(lod_hash PRIVATE veneer_proto veneer_core veneer_warnings TinyGLTF::TinyGLTF ${CMAKE_DL_LIBS})
add_test(NAME web_viewer_refines_in_chromium
  COMMAND ${CMAKE_COMMAND} -DVENEER=$<TARGET_FILE:veneer> -DLOD_HASH=$<TARGET_FILE:lod_hash>
    -DNODE=${NODE_EXECUTABLE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/viewer
    -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.cmake)
set_tests_properties(web_viewer_refines_in_chromium PROPERTIES TIMEOUT 600)

string(MD5 unprivileged_tag "${CMAKE_CURRENT_BINARY_DIR}")  # a /tmp folder every user can reach
add_test(NAME runs_as_an_unprivileged_user
  COMMAND ${CMAKE_COMMAND} -DVENEER=$<TARGET_FILE:veneer> -DOUT=/tmp/veneer-unprivileged-${unprivileged_tag}
    -DMODEL=${CMAKE_CURRENT_SOURCE_DIR}/data/models/painted_wooden_stool/painted_wooden_stool_1k.gltf
    -P ${CMAKE_CURRENT_SOURCE_DIR}/unprivileged.cmake)

add_test(NAME report_writes_table_contact_sheet_and_plot
  COMMAND ${CMAKE_COMMAND} -DVENEER=$<TARGET_FILE:veneer> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/report
    -DMODEL=${CMAKE_CURRENT_SOURCE_DIR}/data/models/painted_wooden_stool/painted_wooden_stool_1k.gltf
    -P ${CMAKE_CURRENT_SOURCE_DIR}/report_check.cmake)

add_test(NAME peer_plot_draws_each_model
  COMMAND ${CMAKE_COMMAND} -DNODE=${NODE_EXECUTABLE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/output/peer_plot -P ${CMAKE_CURRENT_SOURCE_DIR}/peer_plot_check.cmake)

if(VENEER_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
