# The bundled sample character: generated deterministically at build time.
add_executable(ikg_make_walker
  character/make_walker.cpp
  character/curves.cpp
  character/glb.cpp
  character/mesh.cpp
  character/rig.cpp
  character/walk_cycle.cpp)
target_link_libraries(ikg_make_walker PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)

set(IKG_SAMPLE_CHARACTER ${PROJECT_BINARY_DIR}/samples/walker.glb)
add_custom_command(OUTPUT ${IKG_SAMPLE_CHARACTER}
  COMMAND ikg_make_walker ${IKG_SAMPLE_CHARACTER}
  DEPENDS ikg_make_walker
  COMMENT "Generating the sample character walker.glb")
add_custom_target(ikg_sample_character ALL DEPENDS ${IKG_SAMPLE_CHARACTER})

# The terrain sample's heightfield (a slope and steps along the walker's path), generated the same way.
add_executable(ikg_make_terrain terrain/make_terrain.cpp)
target_link_libraries(ikg_make_terrain PRIVATE ikg::runtime)
set(IKG_SAMPLE_TERRAIN ${PROJECT_BINARY_DIR}/samples/terrain.exr)
add_custom_command(OUTPUT ${IKG_SAMPLE_TERRAIN}
  COMMAND ikg_make_terrain ${IKG_SAMPLE_TERRAIN}
  DEPENDS ikg_make_terrain
  COMMENT "Generating the terrain sample's heightfield terrain.exr")
add_custom_target(ikg_sample_terrain ALL DEPENDS ${IKG_SAMPLE_TERRAIN})

# The sample graphs, copied beside the generated files so that the terrain graphs find terrain.exr
# relative to themselves ("../terrain.exr").
file(GLOB ikg_sample_graphs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/graphs/*.json)
foreach(graph ${ikg_sample_graphs})
  get_filename_component(name ${graph} NAME)
  configure_file(${graph} ${PROJECT_BINARY_DIR}/samples/graphs/${name} COPYONLY)
endforeach()
