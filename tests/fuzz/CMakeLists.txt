# libFuzzer targets beyond the decoders' (proto/fuzz): the upload importer, the manifest reader,
# texture previews, our request parsing, and what a build does to an accepted upload (decimation,
# the progressive record, encode and decode). clang only; scripts/fuzz builds and runs them.
add_executable(fuzz_import import_fuzzer.cpp)
target_link_libraries(fuzz_import PRIVATE veneer_core TinyGLTF::TinyGLTF)
add_executable(fuzz_manifest manifest_fuzzer.cpp)
target_link_libraries(fuzz_manifest PRIVATE veneer_proto TinyGLTF::TinyGLTF)
add_executable(fuzz_preview preview_fuzzer.cpp)
target_link_libraries(fuzz_preview PRIVATE veneer_core TinyGLTF::TinyGLTF)
add_executable(fuzz_request request_fuzzer.cpp)
target_link_libraries(fuzz_request PRIVATE veneer_server TinyGLTF::TinyGLTF)
foreach(t fuzz_import fuzz_manifest fuzz_preview fuzz_request)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_build build_fuzzer.cpp)
target_link_libraries(fuzz_build PRIVATE veneer_proto veneer_core TinyGLTF::TinyGLTF)
target_link_options(fuzz_build PRIVATE -fsanitize=fuzzer)
