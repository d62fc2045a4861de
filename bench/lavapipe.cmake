# The lavapipe experiments of bench/NOTES.md (GPU section): bench/shaders/transform_uniform.comp
# (QUADS = 8 and 16) and transform_texel.comp compiled at build time into headers in the build
# tree, for the gpu_transform/kernel/packed/affine/{uniform_*,texel_*} rows of vqm_bench_gpu.
if(TARGET vqm_bench_gpu)
  find_program(VQM_GLSLANG_VALIDATOR glslangValidator REQUIRED)
  set(vqm_bench_shader_out ${CMAKE_CURRENT_BINARY_DIR}/shaders)
  file(MAKE_DIRECTORY ${vqm_bench_shader_out})
  set(vqm_bench_shader_src ${CMAKE_CURRENT_LIST_DIR}/shaders/transform_uniform.comp)
  set(vqm_bench_shader_headers)
  foreach(quads 8 16)
    set(hdr ${vqm_bench_shader_out}/transform_uniform_q${quads}.h)
    add_custom_command(OUTPUT ${hdr}
      COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env vulkan1.1 -DQUADS=${quads}
              --vn k_transform_uniform_q${quads} -o ${hdr} ${vqm_bench_shader_src}
      MAIN_DEPENDENCY ${vqm_bench_shader_src}
      COMMENT "Compiling the lavapipe experiment shader (QUADS=${quads})" VERBATIM)
    list(APPEND vqm_bench_shader_headers ${hdr})
  endforeach()
  # k_transform_texel_s<TEXEL_STORE>_p<PPI>_g<guard>
  foreach(variant "0;8;1" "1;8;1" "0;4;1" "0;16;1" "0;8;0")
    list(GET variant 0 store)
    list(GET variant 1 ppi)
    list(GET variant 2 guard)
    if(guard)
      set(noguard 0)
    else()
      set(noguard 1)
    endif()
    set(name transform_texel_s${store}_p${ppi}_g${guard})
    set(hdr ${vqm_bench_shader_out}/${name}.h)
    add_custom_command(OUTPUT ${hdr}
      COMMAND ${VQM_GLSLANG_VALIDATOR} -V --target-env vulkan1.1 -DTEXEL_STORE=${store}
              -DPPI=${ppi} -DNO_GUARD=${noguard} --vn k_${name} -o ${hdr}
              ${CMAKE_CURRENT_LIST_DIR}/shaders/transform_texel.comp
      MAIN_DEPENDENCY ${CMAKE_CURRENT_LIST_DIR}/shaders/transform_texel.comp
      COMMENT "Compiling the lavapipe texel-buffer experiment (TEXEL_STORE=${store}, PPI=${ppi})"
      VERBATIM)
    list(APPEND vqm_bench_shader_headers ${hdr})
  endforeach()
  target_sources(vqm_bench_gpu PRIVATE ${vqm_bench_shader_headers})
  target_include_directories(vqm_bench_gpu PRIVATE ${vqm_bench_shader_out})
  target_compile_definitions(vqm_bench_gpu PRIVATE VQM_BENCH_UNIFORM_EXPERIMENT=1)
endif()
