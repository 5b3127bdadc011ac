add_library(veneer_core STATIC
  status.cpp
  asset.cpp
  mesh_query.cpp
  weld.cpp
  io/import.cpp
  io/gltf_import.cpp
  io/obj_import.cpp
  io/zip_import.cpp
  io/gltf_export.cpp
  io/obj_export.cpp
  io/image_info.cpp
  io/draco_header.cpp
  io/image_preview.cpp
  decimate.cpp
  texture_contrast.cpp
  surface_refit.cpp
  progressive.cpp
  refine.cpp
  render/raster.cpp
  render/eval.cpp
)
target_link_libraries(veneer_core
  PUBLIC nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE veneer_warnings
          TinyGLTF::TinyGLTF   # must precede draco::draco (DEPS.md: libdraco exports its own tinygltf)
          draco::draco         # shared only; never draco_static
          PkgConfig::STB PkgConfig::PNG PkgConfig::TURBOJPEG Eigen3::Eigen ZLIB::ZLIB)   # zlib: deflated entries of zip uploads
