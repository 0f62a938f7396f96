# tessera_worker: a worker's GPU side (device, resources, pipeline, the region renderer).
add_library(tessera_worker STATIC
  vk_check.cpp
  device.cpp
  resources.cpp
  pipeline.cpp
  gpu_scene.cpp
  renderer.cpp
)
target_include_directories(tessera_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tessera_worker PUBLIC tessera_shared PRIVATE Vulkan::Vulkan tessera_shaders tessera_warnings)
