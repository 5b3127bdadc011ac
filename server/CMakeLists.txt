# veneer_server: the HTTP LoD service (store, build jobs, routes).
# A static library: store.cpp and hash.cpp need neither proto nor httplib, so the store tests
# link against it alone.
add_library(veneer_server STATIC
  hash.cpp
  store.cpp
  build.cpp
  lod.cpp
  metrics.cpp
  routes.cpp
  server.cpp
)
target_link_libraries(veneer_server
  PUBLIC veneer_proto veneer_core PkgConfig::HTTPLIB Threads::Threads
  PRIVATE veneer_warnings ZLIB::ZLIB)   # zlib: the viewer files, gzipped once
