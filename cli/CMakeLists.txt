add_executable(veneer
  main.cpp
  cli_util.cpp
  inspect_command.cpp
  convert_command.cpp
  eval_command.cpp
  simplify_command.cpp
  report_command.cpp
)
target_link_libraries(veneer PRIVATE veneer_core veneer_warnings)
