cmake_minimum_required(VERSION 3.25)
project(ikgraph VERSION 0.1.0 DESCRIPTION "Animation graph with an IK plugin" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(IKG_BUILD_TESTS "Build the Catch2 tests" ON)
option(IKG_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(IKG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(IKG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# ikgraph and the IK module each carry their own copy of the C++ runtime: loading libstdc++.so
# took about 1.2 ms of each ikgraph start (a whole-process bake's serial part). They already share
# no C++ symbols (the module hides all but its C entry point), and both free through the C library.
# Off under the sanitizers, which bring their own operator new.
include(CMakeDependentOption)
cmake_dependent_option(IKG_STATIC_CXX_RUNTIME
  "Link libstdc++ statically into ikgraph and the IK plugin module" ON
  "NOT IKG_SANITIZE;CMAKE_CXX_COMPILER_ID MATCHES GNU|Clang" OFF)
add_compile_options(-Wall -Wextra -Wpedantic)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TinyGLTF REQUIRED)
find_package(OpenEXR 3 REQUIRED)  # Debian 12: 3.1; ikg_runtime links OpenEXR::OpenEXRCore only
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

include(GNUInstallDirs)

add_subdirectory(runtime)
add_subdirectory(graph)
add_subdirectory(plugin)
add_subdirectory(samples)
add_subdirectory(tools/ikgraph)

if(IKG_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(IKG_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# The CMake package: find_package(ikgraph) gives ikg::runtime.
include(CMakePackageConfigHelpers)
install(EXPORT ikgraphTargets NAMESPACE ikg:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ikgraph)
configure_package_config_file(cmake/ikgraphConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ikgraphConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ikgraph)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ikgraphConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ikgraphConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/ikgraphConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ikgraph)
