# Catch2 tests, one executable per layer; files mirror the sources (tests/runtime/sampling_tests.cpp).
include(Catch)

# Where the shared glTF sample assets live; tests that need them skip with a message when absent.
set(IKG_ASSETS_DIR "${PROJECT_SOURCE_DIR}/../shared/assets/gltf" CACHE PATH "glTF sample assets")

add_library(ikg_test_support STATIC support/test_main.cpp support/test_support.cpp
  support/walker_inputs.cpp)
target_include_directories(ikg_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ikg_test_support PUBLIC Catch2::Catch2 ikg::runtime)
target_compile_definitions(ikg_test_support PUBLIC
  IKG_ASSETS_DIR="${IKG_ASSETS_DIR}"
  IKG_SAMPLE_DIR="${PROJECT_BINARY_DIR}/samples"
  IKG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  IKGRAPH_EXE="$<TARGET_FILE:ikgraph>")

# Replaces the global allocator with a counting one: only for the zero-allocation suites.
add_library(ikg_test_allocations STATIC support/allocation_counter.cpp)
target_include_directories(ikg_test_allocations PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

function(ikg_add_test_suite layer)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_tests.cpp)
  add_executable(ikg_${layer}_tests ${sources})
  target_link_libraries(ikg_${layer}_tests PRIVATE ikg_test_support ${ARGN})
  add_dependencies(ikg_${layer}_tests ikgraph ikg_sample_character)
  # Test cases tagged [validator] run the Khronos glTF-Validator from tests/node, so they wait for
  # its `npm ci` fixture and carry the node label (one label: Catch.cmake flattens lists).
  # --warn NoTests: a ctest entry whose name does not select its test case fails instead of
  # passing with nothing run (a ';' in a test name splits it in CMake's lists, and a leading '-'
  # reads as an option: names use neither).
  catch_discover_tests(ikg_${layer}_tests TEST_SPEC "~[validator]~[chromium]" EXTRA_ARGS --warn NoTests
                       PROPERTIES LABELS ${layer})
  catch_discover_tests(ikg_${layer}_tests TEST_SPEC "[validator]" EXTRA_ARGS --warn NoTests
                       PROPERTIES LABELS node FIXTURES_REQUIRED node_modules)
  # [chromium]: pages rendered in headless Chromium (skipped with a message where it is absent).
  catch_discover_tests(ikg_${layer}_tests TEST_SPEC "[chromium]" EXTRA_ARGS --warn NoTests
                       PROPERTIES LABELS chromium)
endfunction()

ikg_add_test_suite(runtime)
# ground_tests writes heightfields as other tools do (half, tiled) with OpenEXRCore itself.
target_link_libraries(ikg_runtime_tests PRIVATE OpenEXR::OpenEXRCore)
ikg_add_test_suite(tools ikgraph_report)
ikg_add_test_suite(samples)
# The samples tests run the character generator itself to check that its output is reproducible.
target_compile_definitions(ikg_samples_tests PRIVATE IKG_MAKE_WALKER_EXE="$<TARGET_FILE:ikg_make_walker>")
target_compile_definitions(ikg_samples_tests PRIVATE IKG_MAKE_TERRAIN_EXE="$<TARGET_FILE:ikg_make_terrain>")
add_dependencies(ikg_samples_tests ikg_sample_terrain)
ikg_add_test_suite(graph ikg::graph ikg_test_allocations)
ikg_add_test_suite(plugin ikg::ik_solvers ikg::ik ikg_test_allocations)
add_subdirectory(fixtures)

# The node side: three.js as an independent reference and the Khronos glTF-Validator.
add_subdirectory(node)

# Graph tests through `ikgraph test`.
add_subdirectory(graph_specs)

# find_package(ikgraph) from an installed copy, as a downstream project uses it.
add_test(NAME package_consumer COMMAND ${CMAKE_COMMAND}
  -D BUILD_DIR=${PROJECT_BINARY_DIR} -D SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package
  -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_consumer -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run.cmake)
set_tests_properties(package_consumer PROPERTIES LABELS package)
