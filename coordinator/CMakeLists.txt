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
  bench_simplify.cpp
)
# The coordinator starts tessera-worker from its own directory.
add_dependencies(tessera tessera-worker)
# meshoptimizer: only for `bench simplify`'s comparison (Debian ships its CMake config).
find_package(meshoptimizer REQUIRED)
target_link_libraries(tessera PRIVATE tessera_shared tessera_worker CLI11::CLI11 meshoptimizer::meshoptimizer tessera_warnings)
