# tessera: the coordinator executable and its commands.
add_executable(tessera
  main.cpp
  scene_options.cpp
  info_command.cpp
  prep_command.cpp
  render_command.cpp
  bench_command.cpp
  export_command.cpp
  wall_run.cpp
  worker_processes.cpp
  run_report.cpp
  bench_wall.cpp
)
# The coordinator starts tessera-worker from its own directory.
add_dependencies(tessera tessera-worker)
target_link_libraries(tessera PRIVATE tessera_shared tessera_worker CLI11::CLI11 tessera_warnings)
