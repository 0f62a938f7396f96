find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area, each with tests/test_main.cpp (validation layer on: the render
# tests assert it reported nothing).
function(tessera_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "VULKAN" "" "")
  add_executable(${name} ${name}.cpp test_main.cpp ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE tessera_shared tessera_worker tessera_shaders GTest::gtest tessera_warnings)
  target_compile_definitions(${name} PRIVATE
    TESSERA_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    TESSERA_EXECUTABLE="$<TARGET_FILE:tessera>"
    TESSERA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    $<$<AND:$<BOOL:${arg_VULKAN}>,$<BOOL:${TESSERA_SANITIZE}>>:TESSERA_TEST_WITHOUT_LEAK_CHECK>)
  add_dependencies(${name} tessera)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

tessera_test(scene_test test_scenes.cpp)
tessera_test(gltf_loader_test test_scenes.cpp)
tessera_test(ply_loader_test)
tessera_test(plant_test)
tessera_test(balance_test)
tessera_test(wall_file_test)
tessera_test(shared_segment_test)
tessera_test(transport_test)
tessera_test(camera_path_test test_scenes.cpp)
tessera_test(lod_selection_test synthetic_lod.cpp)
tessera_test(geometry_residency_test synthetic_lod.cpp test_scenes.cpp)
tessera_test(render_region_test VULKAN test_scenes.cpp)
tessera_test(lod_render_test VULKAN synthetic_lod.cpp test_scenes.cpp)
tessera_test(render_golden_test VULKAN test_scenes.cpp)
tessera_test(cli_test VULKAN tessera_process.cpp)
tessera_test(wall_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(fault_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(display_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(lod_simplify_test lod_meshes.cpp)
tessera_test(scene_cache_test VULKAN test_scenes.cpp tessera_process.cpp)
