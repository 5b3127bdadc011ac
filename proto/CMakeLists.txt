# veneer_proto: the wire format (spec: proto/FORMAT.md). Draco for the base mesh, our own
# range-coded batches for the splits, nlohmann-json for the manifest.
add_library(veneer_proto STATIC
  quantize.cpp
  base_codec.cpp
  batch_codec.cpp
  encode.cpp
)
target_link_libraries(veneer_proto
  PUBLIC veneer_core nlohmann_json::nlohmann_json
  # TinyGLTF must come before draco on every link line (DEPS.md: libdraco exports its own older
  # tinygltf); core_tests' link guard checks the binding
  PRIVATE TinyGLTF::TinyGLTF draco::draco veneer_warnings)
# The chart prediction (FORMAT.md 4.3, version 3) is double arithmetic that the browser client
# repeats operation by operation: no fused multiply-adds, whatever -march a build uses.
target_compile_options(veneer_proto PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
