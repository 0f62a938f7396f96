find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area; every test runs with the Vulkan validation layer on, and the
# render tests assert it reported nothing.
function(tessera_test name)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    return()
  endif()
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE tessera_shared tessera_worker GTest::gtest_main tessera_warnings)
  target_compile_definitions(${name} PRIVATE
    TESSERA_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    TESSERA_EXECUTABLE="$<TARGET_FILE:tessera>")
  #TMP add_dependencies(${name} tessera)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TESSERA_VALIDATION=1;LP_NUM_THREADS=1" TIMEOUT 600)
endfunction()

tessera_test(scene_test test_scenes.cpp)
tessera_test(gltf_loader_test)
tessera_test(ply_loader_test)
tessera_test(plant_test)
tessera_test(render_region_test test_scenes.cpp)
tessera_test(render_golden_test test_scenes.cpp)
tessera_test(cli_test)
