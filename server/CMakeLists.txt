# veneer_server: the HTTP LoD service (store, jobs, routes). Arrives with its issue.
add_library(veneer_server INTERFACE)
target_link_libraries(veneer_server INTERFACE veneer_proto PkgConfig::HTTPLIB Threads::Threads)
