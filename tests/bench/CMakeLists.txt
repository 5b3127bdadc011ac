# Bench-only tools for tests/bench/peer_bench.sh (the peer comparison bench; not tests).
#   openmesh_peer  OpenMesh DecimaterT + ModQuadricT through Veneer's importer/exporter
#   ply_bridge     Veneer asset <-> textured PLY (per-wedge UVs) for MeshLab's meshlabserver
add_executable(openmesh_peer openmesh_peer.cpp)
target_link_libraries(openmesh_peer PRIVATE veneer_core veneer_warnings OpenMeshTools OpenMeshCore)

add_executable(ply_bridge ply_bridge.cpp)
target_link_libraries(ply_bridge PRIVATE veneer_core veneer_warnings PkgConfig::STB)

# bench_decimate: speed and peak heap of core::decimate next to meshopt_simplify and OpenMesh's
# DecimaterT + ModQuadricT (a bench binary, not a test; writes docs/bench/decimate.md)
find_package(meshoptimizer REQUIRED CONFIG)
add_executable(bench_decimate decimate_bench.cpp)
target_link_libraries(bench_decimate PRIVATE veneer_core veneer_warnings meshoptimizer::meshoptimizer
  OpenMeshTools OpenMeshCore)
target_compile_options(bench_decimate PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # OpenMesh PropertyT
target_compile_definitions(bench_decimate PRIVATE
  VENEER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VENEER_SHARED_MODELS_DIR="${VENEER_SHARED_MODELS}"
  VENEER_CORE_LIB="$<TARGET_FILE:veneer_core>"
  VENEER_VERSION="${PROJECT_VERSION}")

# bench_refine: split apply rate of core/refine.h and bytes of the record per split
add_executable(bench_refine refine_bench.cpp)
target_link_libraries(bench_refine PRIVATE veneer_core veneer_warnings)
target_compile_definitions(bench_refine PRIVATE VENEER_SHARED_MODELS_DIR="${VENEER_SHARED_MODELS}")

# bench_proto: bytes of the wire format per field, against Draco single-rate, and decode speed
add_executable(bench_proto proto_bench.cpp)
target_link_libraries(bench_proto PRIVATE veneer_proto veneer_warnings TinyGLTF::TinyGLTF draco::draco)
target_compile_definitions(bench_proto PRIVATE VENEER_SHARED_MODELS_DIR="${VENEER_SHARED_MODELS}")
