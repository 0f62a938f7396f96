# tessera: the coordinator executable and its commands.
add_executable(tessera
  main.cpp
  scene_options.cpp
  info_command.cpp
  prep_command.cpp
  render_command.cpp
  bench_command.cpp
  export_command.cpp
  run_options.cpp
  crowd_options.cpp
  display_check.cpp
  wall_run.cpp
  wall_scene.cpp
  mpi_wall_run.cpp
  image_writer.cpp
  worker_processes.cpp
  run_report.cpp
  run_breakdown.cpp
  study_file.cpp
  study_results.cpp
  study_command.cpp
  chrome_trace.cpp
  bench_scale.cpp
  bench_trace.cpp
  bench_exchange.cpp
  bench_wall.cpp
  bench_simplify.cpp
  bench_lod.cpp
  bench_quality.cpp
  render_worker.cpp
  interrupt_signals.cpp
)
# The coordinator starts tessera-worker from its own directory.
add_dependencies(tessera tessera-worker)
# meshoptimizer: only for `bench simplify`'s comparison (Debian ships its CMake config).
find_package(meshoptimizer REQUIRED)
# xcb: window mode checks that the wall's X displays can be reached before starting workers.
pkg_check_modules(XCB REQUIRED IMPORTED_TARGET xcb)
target_link_libraries(tessera PRIVATE tessera_shared tessera_wall_mpi CLI11::CLI11 meshoptimizer::meshoptimizer PkgConfig::XCB
  tessera_warnings)

# The coordinator never touches a device: every Vulkan call runs in a worker process, so a
# driver crash ends a worker, not the run. Checked here over everything the executable links.
include(${PROJECT_SOURCE_DIR}/cmake/forbid_links.cmake)
tessera_forbid_links(tessera tessera_worker tessera_wall_worker Vulkan::Vulkan)
