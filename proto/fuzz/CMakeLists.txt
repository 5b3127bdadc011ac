# libFuzzer targets for the decoders (clang only; scripts/fuzz builds and runs them).
add_library(veneer_fuzz_support STATIC ${PROJECT_SOURCE_DIR}/tests/support/mesh_factory.cpp)
target_link_libraries(veneer_fuzz_support PUBLIC veneer_core PRIVATE PkgConfig::STB ZLIB::ZLIB)
foreach(name base batch)
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_link_libraries(fuzz_${name} PRIVATE veneer_proto veneer_fuzz_support TinyGLTF::TinyGLTF)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
