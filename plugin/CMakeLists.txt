# The IK plugin, laid out like an Unreal plugin: solvers/ (pure math, like AnimationCore) and
# nodes/ (thin graph nodes). ikg::ik_solvers is usable alone, without the graph.
file(GLOB ikg_solver_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/solvers/*.cpp)
add_library(ikg_ik_solvers STATIC ${ikg_solver_sources})
add_library(ikg::ik_solvers ALIAS ikg_ik_solvers)
set_target_properties(ikg_ik_solvers PROPERTIES EXPORT_NAME ik_solvers OUTPUT_NAME ikg_ik_solvers
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(ikg_ik_solvers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ikg_ik_solvers PUBLIC Eigen3::Eigen)
target_compile_features(ikg_ik_solvers PUBLIC cxx_std_20)
# The solvers never read errno: sqrt then inlines without its error branch (hot in every solve).
target_compile_options(ikg_ik_solvers PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno>)
install(TARGETS ikg_ik_solvers EXPORT ikgraphTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# ikg::ik: the plugin's graph nodes and register_ik_nodes(), to embed the plugin statically (tests,
# a game linking it in) — the same code the loadable module below registers.
file(GLOB ikg_ik_node_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nodes/*.cpp)
add_library(ikg_ik STATIC ${ikg_ik_node_sources})
add_library(ikg::ik ALIAS ikg_ik)
set_target_properties(ikg_ik PROPERTIES EXPORT_NAME ik OUTPUT_NAME ikg_ik
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(ikg_ik PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/nodes/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ikg_ik PUBLIC ikg::graph ikg::ik_solvers)
install(TARGETS ikg_ik EXPORT ikgraphTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY nodes/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# ikg_ik_plugin: the loadable module with the C entry point, in the plugins folder beside the
# ikgraph executable (where ikgraph looks first) together with its descriptor. It embeds its own
# copy of the graph and solver code: everything but the entry point is hidden, so it never binds
# to the host's symbols or another module's.
set(ikg_plugins_dir ${PROJECT_BINARY_DIR}/tools/ikgraph/plugins)
add_library(ikg_ik_plugin MODULE module/ik_module.cpp)
set_target_properties(ikg_ik_plugin PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${ikg_plugins_dir}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_link_options(ikg_ik_plugin PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
if(IKG_STATIC_CXX_RUNTIME)
  target_link_options(ikg_ik_plugin PRIVATE -static-libstdc++)
endif()
target_link_libraries(ikg_ik_plugin PRIVATE ikg::ik)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/ik.plugin.json ${ikg_plugins_dir}/ik.plugin.json COPYONLY)
# Installed the same way: plugins/ beside the installed ikgraph.
install(TARGETS ikg_ik_plugin LIBRARY DESTINATION ${CMAKE_INSTALL_BINDIR}/plugins)
install(FILES ik.plugin.json DESTINATION ${CMAKE_INSTALL_BINDIR}/plugins)
