# Node-side checks: three.js as an independent reference for poses, and the
# Khronos glTF-Validator for every file ikgraph writes. Label `node`.
find_program(IKG_NODE node)
find_program(IKG_NPM npm)
if(NOT IKG_NODE OR NOT IKG_NPM)
  message(STATUS "node or npm not found: the node-side checks (three.js, glTF-Validator) are not added")
  return()
endif()

set(node_dir "${CMAKE_CURRENT_SOURCE_DIR}")
set(ikgraph_exe "$<TARGET_FILE:ikgraph>")
set(walker "${PROJECT_BINARY_DIR}/samples/walker.glb")

# `npm ci` once per run (skipped when node_modules matches the lock), before every node test.
add_test(NAME node.npm_ci
         COMMAND ${CMAKE_COMMAND} -DNPM=${IKG_NPM} -DDIR=${node_dir} -P ${node_dir}/npm_ci.cmake)
set_tests_properties(node.npm_ci PROPERTIES FIXTURES_SETUP node_modules LABELS node TIMEOUT 600)

function(ikg_node_test name)
  add_test(NAME ${name} COMMAND ${IKG_NODE} ${ARGN} WORKING_DIRECTORY ${node_dir})
  set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED node_modules LABELS node TIMEOUT 300)
endfunction()

# Poses against three.js: one test per clip (and per skin where a file has many).
function(ikg_pose_test name file)
  ikg_node_test(node.pose.${name} compare_pose.mjs --ikgraph ${ikgraph_exe} ${file} ${ARGN})
endfunction()

# Round trip through `ikgraph resample`, to .glb and to .gltf: validator + poses.
function(ikg_roundtrip_tests name file)
  foreach(format glb gltf)
    ikg_node_test(node.roundtrip.${name}.${format}
                  roundtrip.mjs --ikgraph ${ikgraph_exe} ${file} --format ${format} ${ARGN})
  endforeach()
endfunction()

# Foot-planted bakes (issue 6's acceptance: "output valid per the Khronos validator"). The bake is
# a FIXTURES_SETUP test writing into the build tree; the validation requires it (and node_modules),
# so a failed bake fails the validation instead of validating a stale file. The bake also writes
# its animation texture (--exr), which three.js's EXRLoader reads and exr_texture.mjs checks
# against three's own skinning of the baked file.
set(baked_dir "${CMAKE_CURRENT_BINARY_DIR}/baked")
file(MAKE_DIRECTORY "${baked_dir}")
set(sample_graphs "${PROJECT_BINARY_DIR}/samples/graphs")
function(ikg_bake_validate_test name graph input output)
  add_test(NAME node.bake.${name}
           COMMAND ikgraph bake ${sample_graphs}/${graph} --input ${input} --output ${baked_dir}/${output}
                   --exr ${baked_dir}/${output}.exr ${ARGN})
  set_tests_properties(node.bake.${name} PROPERTIES FIXTURES_SETUP baked.${name} LABELS node TIMEOUT 300)
  ikg_node_test(node.validate.${name} validate.mjs ${baked_dir}/${output})
  ikg_node_test(node.exr_texture.${name} exr_texture.mjs ${baked_dir}/${output}.exr ${baked_dir}/${output})
  set_tests_properties(node.validate.${name} node.exr_texture.${name}
                       PROPERTIES FIXTURES_REQUIRED "node_modules;baked.${name}")
endfunction()

# The bundled sample character, built by the samples/ target.
ikg_node_test(node.validate.walker validate.mjs ${walker})
ikg_pose_test(walker ${walker} --clip 0)
ikg_roundtrip_tests(walker ${walker})
ikg_bake_validate_test(walker_foot_plant.glb walker_foot_plant.json ${walker} walker_foot_plant.glb)
ikg_bake_validate_test(walker_foot_plant.gltf walker_foot_plant.json ${walker} walker_foot_plant.gltf)
ikg_bake_validate_test(walker_foot_plant_full_body walker_foot_plant_full_body.json ${walker}
                       walker_foot_plant_full_body.glb)
ikg_bake_validate_test(walker_terrain_slope walker_terrain_slope.json ${walker} walker_terrain_slope.glb)
ikg_bake_validate_test(walker_terrain_steps walker_terrain_steps.json ${walker} walker_terrain_steps.glb)

if(NOT EXISTS "${IKG_ASSETS_DIR}/CesiumMan/CesiumMan.glb")
  add_test(NAME node.assets
           COMMAND ${CMAKE_COMMAND} -E echo "skipped: shared glTF assets not found at ${IKG_ASSETS_DIR}")
  set_tests_properties(node.assets PROPERTIES LABELS node)
  return()
endif()

set(a "${IKG_ASSETS_DIR}")
ikg_pose_test(CesiumMan ${a}/CesiumMan/CesiumMan.glb --clip 0)
foreach(clip Survey Walk Run)
  ikg_pose_test(Fox.${clip} ${a}/Fox/Fox.glb --clip ${clip})
endforeach()
ikg_pose_test(RiggedFigure ${a}/RiggedFigure/RiggedFigure.glb --clip 0)
ikg_pose_test(RiggedSimple ${a}/RiggedSimple/RiggedSimple.glb --clip 0)
ikg_pose_test(SimpleSkin ${a}/SimpleSkin/SimpleSkin.gltf --clip 0)
# 9 clips: STEP, LINEAR and CUBICSPLINE on translation, rotation and scale (names have spaces: by index).
foreach(clip RANGE 8)
  ikg_pose_test(InterpolationTest.${clip} ${a}/InterpolationTest/InterpolationTest.glb --clip ${clip})
endforeach()
# 84 skins over one hierarchy: the first, one in the middle, the last.
foreach(skin 0 41 83)
  ikg_pose_test(RecursiveSkeletons.skin${skin} ${a}/RecursiveSkeletons/RecursiveSkeletons.glb --skin ${skin} --clip 0)
endforeach()

ikg_bake_validate_test(cesiumman_foot_plant cesiumman_foot_plant.json ${a}/CesiumMan/CesiumMan.glb
                       cesiumman_foot_plant.glb)
ikg_bake_validate_test(cesiumman_foot_plant_root_motion cesiumman_foot_plant_root_motion.json
                       ${a}/CesiumMan/CesiumMan.glb cesiumman_foot_plant_root_motion.gltf)
ikg_bake_validate_test(fox_foot_plant fox_foot_plant.json ${a}/Fox/Fox.glb fox_foot_plant.glb --clip Walk)
ikg_bake_validate_test(fox_foot_plant_root_motion fox_foot_plant_root_motion.json ${a}/Fox/Fox.glb
                       fox_foot_plant_root_motion.glb --clip Walk)

ikg_roundtrip_tests(CesiumMan ${a}/CesiumMan/CesiumMan.glb)
ikg_roundtrip_tests(Fox ${a}/Fox/Fox.glb)
ikg_roundtrip_tests(RiggedFigure ${a}/RiggedFigure/RiggedFigure.glb)
ikg_roundtrip_tests(RiggedSimple ${a}/RiggedSimple/RiggedSimple.glb)
ikg_roundtrip_tests(SimpleSkin ${a}/SimpleSkin/SimpleSkin.gltf)
ikg_roundtrip_tests(InterpolationTest ${a}/InterpolationTest/InterpolationTest.glb)
ikg_roundtrip_tests(RecursiveSkeletons ${a}/RecursiveSkeletons/RecursiveSkeletons.glb)
# An explicit --fps, including one that does not divide the clips' lengths.
ikg_node_test(node.roundtrip.Fox.gltf.fps30
              roundtrip.mjs --ikgraph ${ikgraph_exe} ${a}/Fox/Fox.glb --format gltf --fps 30)
ikg_node_test(node.roundtrip.InterpolationTest.glb.fps7
              roundtrip.mjs --ikgraph ${ikgraph_exe} ${a}/InterpolationTest/InterpolationTest.glb --format glb --fps 7)
