# Bench-only tools for tests/bench/peer_bench.sh (the peer comparison bench; not tests).
#   openmesh_peer  OpenMesh DecimaterT + ModQuadricT through Veneer's importer/exporter
#   ply_bridge     Veneer asset <-> textured PLY (per-wedge UVs) for MeshLab's meshlabserver
add_executable(openmesh_peer openmesh_peer.cpp)
target_link_libraries(openmesh_peer PRIVATE veneer_core veneer_warnings OpenMeshTools OpenMeshCore)

add_executable(ply_bridge ply_bridge.cpp)
target_link_libraries(ply_bridge PRIVATE veneer_core veneer_warnings PkgConfig::STB)
