find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area; every test runs with the Vulkan validation layer on, and the
# render tests assert it reported nothing.

# Mesa's Vulkan drivers leak a few allocations from modules they unload, which LeakSanitizer
# cannot attribute; suites that create a Vulkan device run without leak detection.
set(vulkan_test_env "")
if(TESSERA_SANITIZE)
  set(vulkan_test_env ";ASAN_OPTIONS=detect_leaks=0")
endif()

function(tessera_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "VULKAN" "" "")
  set(env "TESSERA_VALIDATION=1;LP_NUM_THREADS=1")
  if(arg_VULKAN)
    string(APPEND env "${vulkan_test_env}")
  endif()
  add_executable(${name} ${name}.cpp ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE tessera_shared tessera_worker GTest::gtest_main tessera_warnings)
  target_compile_definitions(${name} PRIVATE
    TESSERA_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    TESSERA_EXECUTABLE="$<TARGET_FILE:tessera>")
  add_dependencies(${name} tessera)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "${env}" TIMEOUT 600)
endfunction()

tessera_test(scene_test test_scenes.cpp)
tessera_test(gltf_loader_test)
tessera_test(ply_loader_test)
tessera_test(plant_test)
tessera_test(render_region_test VULKAN test_scenes.cpp)
tessera_test(render_golden_test VULKAN test_scenes.cpp)
tessera_test(cli_test VULKAN)
