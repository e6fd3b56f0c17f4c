# The bake's motion-quality report (JSON, table, HTML page): a library, so that tests call it.
add_library(ikgraph_report STATIC quality_report.cpp html_report.cpp)
target_include_directories(ikgraph_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ikgraph_report PUBLIC ikg::runtime ikg::graph nlohmann_json::nlohmann_json)

# The ikgraph command-line program.
add_executable(ikgraph
  main.cpp
  cli.cpp
  commands/info.cpp
  commands/pose.cpp
  commands/resample.cpp
  commands/graph.cpp
  commands/bake.cpp
  commands/test.cpp
  bake_inputs.cpp
  graph_job.cpp
  progress.cpp
  reduce.cpp
)
target_include_directories(ikgraph PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ikgraph PRIVATE ikgraph_report ikg::runtime ikg::graph CLI11::CLI11 nlohmann_json::nlohmann_json)
if(IKG_STATIC_CXX_RUNTIME)  # see the top-level CMakeLists.txt
  target_link_options(ikgraph PRIVATE -static-libstdc++)
endif()
install(TARGETS ikgraph RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The IK plugin is loaded from plugins/ beside the executable: build it with the program.
add_dependencies(ikgraph ikg_ik_plugin)
