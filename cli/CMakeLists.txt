add_executable(veneer
  main.cpp
  cli_util.cpp
  inspect_command.cpp
  convert_command.cpp
  eval_command.cpp
  simplify_command.cpp
  report_command.cpp
  serve_command.cpp
  build_command.cpp
)
target_link_libraries(veneer PRIVATE veneer_core veneer_server veneer_warnings)
# veneer serve's default --web: the repository's web/ folder
target_compile_definitions(veneer PRIVATE VENEER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
