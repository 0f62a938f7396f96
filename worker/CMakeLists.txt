# tessera_worker: a worker's GPU side (device, resources, pipeline, the region renderer).
add_library(tessera_worker STATIC
  vk_check.cpp
  device.cpp
  resources.cpp
  pipeline.cpp
  geometry_residency.cpp
  device_geometry.cpp
  renderer.cpp
  tiled_render.cpp
)
target_include_directories(tessera_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tessera_worker PUBLIC tessera_shared PRIVATE Vulkan::Vulkan tessera_shaders tessera_warnings)

# tessera-worker: the per-GPU process the coordinator starts (fork + exec).
# Window mode presents through X11 (xcb) surfaces.
pkg_check_modules(XCB REQUIRED IMPORTED_TARGET xcb)
add_library(tessera_wall_worker STATIC wall_worker.cpp shm_worker_link.cpp mpi_worker_link.cpp tile_presenter.cpp test_faults.cpp render_service_worker.cpp region_outlines.cpp)
target_link_libraries(tessera_wall_worker PUBLIC tessera_worker tessera_wall_mpi PRIVATE Vulkan::Vulkan PkgConfig::XCB tessera_warnings)
add_executable(tessera-worker worker_main.cpp)
target_link_libraries(tessera-worker PRIVATE tessera_wall_worker CLI11::CLI11 tessera_warnings)
# Next to `tessera`, which starts it from its own directory.
set_target_properties(tessera-worker PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/coordinator)
