# The libraries coordinator and workers both link. No Vulkan here.

# tessera_util: errors, parsing, files, images, logging, threads.
add_library(tessera_util STATIC
  util/file.cpp
  util/mapped_file.cpp
  util/huge_pages.cpp
  util/process_memory.cpp
  util/process_usage.cpp
  util/image.cpp
  util/bitmap_font.cpp
  util/logging.cpp
  util/parse.cpp
  util/thread_pool.cpp
  util/frame_list.cpp
)
target_include_directories(tessera_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tessera_util PUBLIC spdlog::spdlog fmt::fmt Threads::Threads PRIVATE tessera_warnings PkgConfig::STB)

# tessera_transport: the frame exchange and the barriers; moves bytes, knows no scene.
add_library(tessera_transport STATIC
  transport/shared_segment.cpp
  transport/exchange_segment.cpp
  transport/byte_ring.cpp
  transport/piece_stream.cpp
  transport/shm_transport.cpp
  transport/futex_wait.cpp
)
target_link_libraries(tessera_transport PUBLIC tessera_util Boost::headers rt PRIVATE tessera_warnings)

if(TESSERA_TSAN)
  return()  # the tsan build is the transport and its tests alone
endif()

# tessera_transport_mpi: the transport between machines, workers as MPI ranks (Open MPI).
if(NOT TESSERA_FUZZ)
  find_package(MPI REQUIRED COMPONENTS CXX)
  add_library(tessera_transport_mpi STATIC transport/mpi_transport.cpp transport/mpi_segment_share.cpp)
  target_link_libraries(tessera_transport_mpi PUBLIC tessera_transport MPI::MPI_CXX PRIVATE tessera_warnings)
endif()

# tessera_shared: the scene, its loaders and cache, LOD, balancing, the wall's shared memory.
add_library(tessera_shared STATIC
  scene/scene.cpp
  scene/camera.cpp
  scene/object_hierarchy.cpp
  scene/replicate.cpp
  scene/camera_path.cpp
  scene/walkthrough.cpp
  scene/canvas.cpp
  scene/ground.cpp
  scene/footprints.cpp
  wall/wall_layout.cpp
  balance/gpu_tree.cpp
  balance/strip_split.cpp
  balance/balancer.cpp
  loaders/gltf_loader.cpp
  loaders/gltf_file.cpp
  loaders/gltf_schema.cpp
  loaders/gltf_accessors.cpp
  loaders/tinygltf_load.cpp
  loaders/gltf_writer.cpp
  loaders/ply_loader.cpp
  cache/scene_cache.cpp
  source/scene_spec.cpp
  source/scene_source.cpp
  source/scene_input_hash.cpp
  source/cached_scene.cpp
  cache/crowd_cache.cpp
  plant/plant_generator.cpp
  plant/process_unit.cpp
  plant/tank_farm.cpp
  plant/steel_structure.cpp
  plant/pipe_routing.cpp
  plant/unit_parts.cpp
  plant/part_cache.cpp
  plant/part_meshes.cpp
  lod/lod_error.cpp
  lod/lod_selection.cpp
  wall/scene_segment.cpp
  wall/run_control.cpp
  wall/render_service.cpp
  wall/display_surface.cpp
  wall/published_selection.cpp
  wall/tile_owners.cpp
  wall/wall_file.cpp
  wall/trace_segment.cpp
  wall/stats_overlay.cpp
  lod/cluster_mesh.cpp
  lod/far_field.cpp
  lod/proxy_mesh.cpp
  lod/simplify_mesh.cpp
  lod/prepare_lod.cpp
  lod/hausdorff.cpp
  lod/triangle_tree.cpp
  crowd/character.cpp
  crowd/animation.cpp
  crowd/crowd_assets.cpp
  crowd/crowd_placement.cpp
  crowd/crowd_segment.cpp
  crowd/crowd_scene.cpp
  crowd/procedural_characters.cpp
  crowd/procedural_creatures.cpp
  crowd/procedural_body.cpp
  crowd/procedural_motion.cpp
  loaders/gltf_character.cpp
  loaders/gltf_character_accessors.cpp
  loaders/gltf_character_skeleton.cpp
  loaders/gltf_character_mesh.cpp
  loaders/gltf_character_animation.cpp
)
target_include_directories(tessera_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tessera_shared
  PUBLIC tessera_util tessera_transport glm::glm
  PRIVATE tessera_warnings TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json PkgConfig::STB PkgConfig::XXHASH)

# tessera_wall_mpi: the control plane of a wall whose workers are MPI ranks.
if(NOT TESSERA_FUZZ)
  add_library(tessera_wall_mpi STATIC wall/mpi_wall_channel.cpp)
  target_link_libraries(tessera_wall_mpi PUBLIC tessera_shared tessera_transport_mpi PRIVATE tessera_warnings)
endif()
