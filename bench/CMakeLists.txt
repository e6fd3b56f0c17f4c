# Google Benchmark programs; run them from the release build (README, "Figures").
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
# humanoid.cpp: the 65-joint benchmark character (humanoid.h), shared by the benchmarks.
add_executable(ikg_bench ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/humanoid.cpp)
# ikg::ik: the IK plugin's graph nodes, embedded statically for the graph IK frame.
target_link_libraries(ikg_bench PRIVATE ikg::runtime ikg::graph ikg::ik_solvers ikg::ik benchmark::benchmark benchmark::benchmark_main)
# cli_bake_bench.cpp times whole `ikgraph bake` processes on the bundled walker.
add_dependencies(ikg_bench ikgraph ikg_sample_character)
target_compile_definitions(ikg_bench PRIVATE IKGRAPH_EXE="$<TARGET_FILE:ikgraph>"
  IKG_SAMPLE_WALKER="${PROJECT_BINARY_DIR}/samples/walker.glb" IKG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
