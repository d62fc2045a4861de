# vqm_render (vqm::render): a small offscreen Vulkan renderer that behaves as an engine would. It
# opens its own instance and device (one queue family with graphics and compute), owns the
# vertex buffers that skinning writes and an index buffer, draws them with diffuse shading and a
# depth buffer into an RGBA8 image and writes PNG files (libpng, Debian libpng-dev). The camera
# maths and the option parsers are plain functions; the crowd helper skins on the CPU with vqm's
# reference. The Vulkan functions come from vqm_gpu's volk (one loader per process).
option(VQM_BUILD_RENDER "Build the offscreen renderer (host/render, libpng) and its example"
  ${PROJECT_IS_TOP_LEVEL})
if(NOT VQM_BUILD_RENDER OR NOT TARGET vqm_gpu)  # the renderer needs Vulkan (VQM_BUILD_GPU)
  return()
endif()
find_package(PNG REQUIRED)

# Graphics shaders, compiled like shaders/CMakeLists.txt's (glslangValidator into headers in the
# build tree, checked by spirv-val), in a list of their own.
find_program(VQM_GLSLANG_VALIDATOR glslangValidator REQUIRED DOC "glslangValidator (Debian: glslang-tools)")
find_program(VQM_SPIRV_VAL spirv-val REQUIRED DOC "spirv-val (Debian: spirv-tools)")
set(vqm_render_target_env vulkan1.1)
set(vqm_render_shader_out ${CMAKE_CURRENT_BINARY_DIR}/include/vqm/render/shaders)
file(MAKE_DIRECTORY ${vqm_render_shader_out})
set(vqm_render_shader_headers)
foreach(shader mesh.vert mesh.frag)
  string(REPLACE "." "_" var ${shader})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/shaders/${shader})
  set(spv ${vqm_render_shader_out}/${var}.spv)
  set(hdr ${vqm_render_shader_out}/${var}.h)
  set(dep ${vqm_render_shader_out}/${var}.d)
  add_custom_command(
    OUTPUT ${hdr} ${spv}
    COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env ${vqm_render_target_env} -o ${spv} ${src}
    COMMAND ${VQM_SPIRV_VAL} --target-env ${vqm_render_target_env} ${spv}
    COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env ${vqm_render_target_env} --vn k_${var}
            --depfile ${dep} -o ${hdr} ${src}
    MAIN_DEPENDENCY ${src}
    DEPFILE ${dep}
    COMMENT "Compiling and validating SPIR-V for ${shader}"
    VERBATIM)
  list(APPEND vqm_render_shader_headers ${hdr})
endforeach()
add_custom_target(vqm_render_shaders DEPENDS ${vqm_render_shader_headers})

add_library(vqm_render STATIC
  src/camera.cpp
  src/options.cpp
  src/png.cpp
  src/crowd.cpp
  src/device.cpp
  src/resources.cpp
  src/pipeline.cpp
  src/renderer.cpp
  src/frame.cpp
  src/shaders.cpp)
add_library(vqm::render ALIAS vqm_render)
add_dependencies(vqm_render vqm_render_shaders)
target_compile_features(vqm_render PUBLIC cxx_std_20)
target_include_directories(vqm_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(vqm_render PUBLIC vqm::vqm vqm::gpu vqm::gltf vqm_sanitizers
  PRIVATE PNG::PNG vqm_warnings)
target_compile_options(vqm_render PRIVATE -Wno-missing-field-initializers)

# The example: K CPU-skinned instances of a model on a grid, one PNG.
add_executable(vqm_example_render example_render.cpp)
target_link_libraries(vqm_example_render PRIVATE vqm::render vqm_warnings vqm_sanitizers)
