# Shaders are name.stage.glsl; each is compiled to SPIR-V at build time and embedded as a
# uint32_t array (kShader_<name>_<stage>) in a generated header under ${binary}/shaders.
set(TESSERA_SHADERS mesh.vert.glsl mesh.frag.glsl reform.comp.glsl skin.comp.glsl)
set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(generated_headers)
foreach(shader ${TESSERA_SHADERS})
  string(REGEX MATCH "^([a-z_]+)\\.([a-z]+)\\.glsl$" _ ${shader})
  set(name ${CMAKE_MATCH_1})
  set(stage ${CMAKE_MATCH_2})
  set(header ${generated_dir}/${name}_${stage}.spv.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${generated_dir}
    COMMAND ${GLSLANG_VALIDATOR} --quiet -V --target-env vulkan1.2 -S ${stage} -I${CMAKE_CURRENT_SOURCE_DIR}
            --vn kShader_${name}_${stage} -o ${header} ${CMAKE_CURRENT_SOURCE_DIR}/${shader}
    DEPENDS ${shader} config.h buffers.h
    COMMENT "glslang ${shader}")
  list(APPEND generated_headers ${header})
endforeach()
add_custom_target(tessera_shader_headers DEPENDS ${generated_headers})

add_library(tessera_shaders INTERFACE)
add_dependencies(tessera_shaders tessera_shader_headers)
target_include_directories(tessera_shaders INTERFACE ${generated_dir} ${CMAKE_CURRENT_SOURCE_DIR})
