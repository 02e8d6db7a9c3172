stepover_add_library(stepover_render
  SOURCES scene.cc camera_rig.cc embree_scene.cc textures.cc renderer.cc sensor.cc ground_truth.cc stereo_pair.cc
  DEPS stepover_core opencv_imgproc opencv_calib3d
  PRIVATE_DEPS embree TBB::tbb)
# The vectorised loops (render/simd.h): no fused multiply-adds, so that every ISA version
# computes the same floats; no errno or FP traps, so that sqrt and compares vectorise.
target_compile_options(stepover_render PRIVATE -ffp-contract=off -fno-math-errno -fno-trapping-math)
# Renderer::Eye holds types of renderer.cc's anonymous namespace: fine in its own
# translation unit, a -Wsubobject-linkage warning inside a unity batch.
set_source_files_properties(renderer.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# Render tests (tests/render/).
foreach(t scene_parse floor_gt geometry stereo_consistency determinism sensor roundtrip cli textures shading prior)
  stepover_add_test(render/${t} SOURCES ${CMAKE_SOURCE_DIR}/tests/render/${t}_test.cc DEPS stepover_render embree TBB::tbb TIMEOUT 120)
endforeach()
