# veneer_proto: the wire format (Draco base mesh, refinement batches, manifest).
# The codec arrives with its issue; until then the target only carries the layer's dependencies.
add_library(veneer_proto INTERFACE)
target_link_libraries(veneer_proto INTERFACE veneer_core nlohmann_json::nlohmann_json)
