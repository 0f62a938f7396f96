# The fuzz build (clang): one libFuzzer target per reader of untrusted files. Seed corpora
# and regression inputs live beside the targets; the main build's tests run them briefly,
# launch/fuzz for longer.
foreach(name fuzz_gltf fuzz_ply fuzz_cache fuzz_camera_path fuzz_wall_file)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE tessera_shared)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
