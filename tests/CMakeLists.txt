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
tessera_test(util_test)
tessera_test(include_graph_test)
tessera_test(scene_segment_test)
tessera_test(shared_segment_test)
tessera_test(transport_test transport_scenarios.cpp)

# The MPI transport, its processes started by mpirun: as root here (--allow-run-as-root), more
# ranks than cores (--oversubscribe), every message over TCP (--mca btl tcp,self).
add_executable(mpi_transport_test mpi_transport_test.cpp transport_scenarios.cpp)
target_link_libraries(mpi_transport_test PRIVATE tessera_transport_mpi GTest::gtest tessera_warnings)
foreach(wall "2;2" "2;3")
  list(GET wall 0 rows)
  list(GET wall 1 columns)
  math(EXPR processes "${rows} * ${columns} + 1")
  add_test(NAME mpi.transport.${rows}x${columns}
    COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe --mca btl tcp,self ${MPIEXEC_NUMPROC_FLAG} ${processes}
            $<TARGET_FILE:mpi_transport_test> ${rows} ${columns})
  set_tests_properties(mpi.transport.${rows}x${columns} PROPERTIES TIMEOUT 300)
endforeach()
add_executable(mpi_segment_share_test mpi_segment_share_test.cpp)
target_link_libraries(mpi_segment_share_test PRIVATE tessera_transport_mpi GTest::gtest tessera_warnings)
add_test(NAME mpi.segment_share
  COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe --mca btl tcp,self ${MPIEXEC_NUMPROC_FLAG} 5
          $<TARGET_FILE:mpi_segment_share_test>)
set_tests_properties(mpi.segment_share PROPERTIES TIMEOUT 300)
tessera_test(mpi_fault_test tessera_process.cpp)
target_compile_definitions(mpi_fault_test PRIVATE TESSERA_MPIEXEC="${MPIEXEC_EXECUTABLE}")
# tessera render --transport mpi under mpirun: composites, stats, trace, faults, the launcher.
tessera_test(mpi_wall_test tessera_process.cpp wall_runs.cpp)
target_compile_definitions(mpi_wall_test PRIVATE TESSERA_MPIEXEC="${MPIEXEC_EXECUTABLE}")
# bench exchange as mpirun's ranks: the coordinator and four workers, every piece over TCP.
add_test(NAME mpi.bench_exchange
  COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe --mca btl tcp,self ${MPIEXEC_NUMPROC_FLAG} 5
          $<TARGET_FILE:tessera> --log-level warn bench exchange --wall 2x2 --tile 64x48 --frames 10 --transport mpi)
set_tests_properties(mpi.bench_exchange PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "exchange transport=mpi\\(btl tcp,self\\) wall=2x2")
tessera_test(camera_path_test test_scenes.cpp)
tessera_test(lod_selection_test synthetic_lod.cpp)
tessera_test(published_selection_test synthetic_lod.cpp)
tessera_test(object_hierarchy_test synthetic_lod.cpp)
tessera_test(far_field_test)
tessera_test(geometry_residency_test synthetic_lod.cpp test_scenes.cpp)
tessera_test(render_region_test VULKAN test_scenes.cpp)
tessera_test(lod_render_test VULKAN synthetic_lod.cpp test_scenes.cpp)
tessera_test(render_golden_test VULKAN test_scenes.cpp)
tessera_test(cli_test VULKAN tessera_process.cpp)
tessera_test(wall_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(fault_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(bench_isolation_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(display_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(lod_simplify_test lod_meshes.cpp)
tessera_test(scene_cache_test VULKAN test_scenes.cpp tessera_process.cpp)
tessera_test(profiling_test VULKAN tessera_process.cpp)
target_link_libraries(profiling_test PRIVATE nlohmann_json::nlohmann_json)
tessera_test(study_test VULKAN tessera_process.cpp wall_runs.cpp)
tessera_test(character_test)
tessera_test(gltf_character_test)
tessera_test(crowd_test VULKAN tessera_process.cpp)

# The tsan and fuzz builds, made as parts of this build (ExternalProject of this same source
# tree with other options) and run by its tests.
if(TESSERA_CHECK_BUILDS)
  include(ExternalProject)
  find_program(TESSERA_CLANGXX clang++ REQUIRED)
  find_program(TESSERA_CLANG clang REQUIRED)
  ExternalProject_Add(tessera_tsan_build
    SOURCE_DIR ${CMAKE_SOURCE_DIR}
    BINARY_DIR ${CMAKE_BINARY_DIR}/tsan
    CMAKE_GENERATOR Ninja
    CMAKE_ARGS -DTESSERA_TSAN=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTESSERA_WERROR=${TESSERA_WERROR}
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON)
  ExternalProject_Add(tessera_fuzz_build
    SOURCE_DIR ${CMAKE_SOURCE_DIR}
    BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz
    CMAKE_GENERATOR Ninja
    CMAKE_ARGS -DTESSERA_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=${TESSERA_CLANGXX}
               -DCMAKE_C_COMPILER=${TESSERA_CLANG}
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON)

  foreach(name transport_test shared_segment_test)
    add_test(NAME tsan.${name} COMMAND ${CMAKE_BINARY_DIR}/tsan/tests/tsan/${name})
    set_tests_properties(tsan.${name} PROPERTIES TIMEOUT 600 ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1 second_deadlock_stack=1")
  endforeach()

  # Each target fuzzes for a short time from its seeds (new inputs into a scratch corpus) and
  # replays every input that once crashed it.
  set(TESSERA_FUZZ_SECONDS 15 CACHE STRING "Seconds each fuzz target runs in the test suite")
  foreach(name gltf ply cache camera_path wall_file)
    set(seeds ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name})
    set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${name})
    set(scratch ${CMAKE_BINARY_DIR}/fuzz-scratch/${name})
    add_test(NAME fuzz.${name}
      COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
        ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzzer ${CMAKE_BINARY_DIR}/fuzz/tests/fuzz/fuzz_${name} ${TESSERA_FUZZ_SECONDS}
        ${scratch} ${seeds} ${regressions})
    set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 600)
  endforeach()
endif()
