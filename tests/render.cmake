# vqm_render (host/render): the camera maths, option parsers and PNG files (suites render_camera,
# render_options, render_png), and the renderer on the Vulkan device under the validation layer
# against silhouettes rasterised by the test (render_gpu, render_device; lavapipe in CI; they fail,
# never skip, without a device).
if(TARGET vqm_render)
  vqm_add_test(test_render SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_render.cpp LIBS vqm::render
    PROPERTIES TIMEOUT 300 LABELS gpu)
endif()
# The example program end to end: four instances, several frames, under the validation layer
# (VQM_VALIDATION=1: any message is exit 1).
if(TARGET vqm_example_render)
  add_test(NAME render_example_crowd COMMAND vqm_example_render
    ${PROJECT_SOURCE_DIR}/tests/data/CesiumMan.glb ${CMAKE_CURRENT_BINARY_DIR}/render_example.png
    --instances 4 --time-step 0.2 --frames 3 --size 160x120 --loop)
  set_tests_properties(render_example_crowd PROPERTIES ENVIRONMENT "VQM_VALIDATION=1" TIMEOUT 120
    LABELS gpu)
endif()
