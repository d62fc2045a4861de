# GLSL compute shaders, compiled at build time into headers in the build tree (never the source
# tree): each <name>.comp becomes <build>/shaders/include/vqm/shaders/<name>.h holding
# `const uint32_t k_<name>[]`, validated by spirv-val on the way. The headers lack <cstdint>;
# host/gpu/src/shaders.cpp includes them after it, and is the only file that does.
#
# Targets:
#   vqm_shaders  INTERFACE: the include directory of the generated headers, and the build-order
#                dependency on generating them. Link it PRIVATE (build interface only).
find_program(VQM_GLSLANG_VALIDATOR glslangValidator REQUIRED
  DOC "glslangValidator (Debian: glslang-tools)")
find_program(VQM_SPIRV_VAL spirv-val REQUIRED DOC "spirv-val (Debian: spirv-tools)")

set(VQM_SHADER_TARGET_ENV vulkan1.1)
set(vqm_shader_out ${CMAKE_CURRENT_BINARY_DIR}/include/vqm/shaders)
file(MAKE_DIRECTORY ${vqm_shader_out})

set(vqm_shader_headers)
# vqm_add_shader(<name>): compiles <name>.comp.
function(vqm_add_shader name)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.comp)
  set(spv ${vqm_shader_out}/${name}.spv)
  set(hdr ${vqm_shader_out}/${name}.h)
  set(dep ${vqm_shader_out}/${name}.d)
  # The header comes last, so that a module spirv-val rejects never leaves a fresh header
  # behind; the depfile (written with the header) lists the #included files.
  add_custom_command(
    OUTPUT ${hdr} ${spv}
    COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env ${VQM_SHADER_TARGET_ENV} -o ${spv} ${src}
    COMMAND ${VQM_SPIRV_VAL} --target-env ${VQM_SHADER_TARGET_ENV} ${spv}
    COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env ${VQM_SHADER_TARGET_ENV} --vn k_${name}
            --depfile ${dep} -o ${hdr} ${src}
    MAIN_DEPENDENCY ${src}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vqm.glsl
    DEPFILE ${dep}
    COMMENT "Compiling and validating SPIR-V for ${name}.comp"
    VERBATIM)
  set(vqm_shader_headers ${vqm_shader_headers} ${hdr} PARENT_SCOPE)
endfunction()

vqm_add_shader(transform_points)
vqm_add_shader(local_to_model)
vqm_add_shader(skin_palette)
vqm_add_shader(skin)

add_custom_target(vqm_shaders_generate DEPENDS ${vqm_shader_headers})
add_library(vqm_shaders INTERFACE)
target_include_directories(vqm_shaders INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/include)
add_dependencies(vqm_shaders vqm_shaders_generate)
