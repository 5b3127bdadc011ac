cmake_minimum_required(VERSION 3.25)
project(veneer VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VENEER_BUILD_TESTS "Build the GoogleTest suites" ON)
option(VENEER_BUILD_BENCHMARKS "Build the bench binaries" ON)
option(VENEER_WERROR "Treat warnings as errors" OFF)
option(VENEER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VENEER_FUZZ "Build the libFuzzer targets only (clang; see scripts/fuzz)" OFF)

find_package(OpenMesh REQUIRED)                  # no version: the Debian config has no version file
find_package(TinyGLTF 2.7 REQUIRED CONFIG)
find_package(draco 1.5 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)                      # zip uploads (zlib1g-dev)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
# texture previews decode uploaded images with these, not with stb_image (core/io/image_preview.cpp)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng>=1.6.24)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib>=0.11)

# Warnings for our own targets only.
add_library(veneer_warnings INTERFACE)
target_compile_options(veneer_warnings INTERFACE
  -Wall -Wextra -Wpedantic
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>   # false positives inside OpenMesh PropertyT
  $<$<BOOL:${VENEER_WERROR}>:-Werror>)

if(VENEER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VENEER_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  set(VENEER_BUILD_TESTS OFF)
endif()

if(VENEER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Headers are included by their path from the repository root: "core/asset.h", "proto/...".
include_directories(${PROJECT_SOURCE_DIR})

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)
if(VENEER_FUZZ)
  add_subdirectory(proto/fuzz)
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(cli)

if(VENEER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
