# ikg::runtime: math, skeletons, clips, sampling, forward kinematics, glTF and EXR I/O.
add_library(ikg_runtime STATIC
  src/atomic_file.cpp
  src/batch_heap.cpp
  src/clip.cpp
  src/exr.cpp
  src/foot_contacts.cpp
  src/forward_kinematics.cpp
  src/ground.cpp
  src/gltf_export.cpp
  src/gltf_import.cpp
  src/json_limits.cpp
  src/key_reduction.cpp
  src/large_buffer.cpp
  src/motion_metrics.cpp
  src/sampling.cpp
  src/skeleton.cpp
  src/transform.cpp
  src/work_queue.cpp
)
add_library(ikg::runtime ALIAS ikg_runtime)
set_target_properties(ikg_runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME ikg_runtime
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(ikg_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ikg_runtime PUBLIC cxx_std_20)
target_link_libraries(ikg_runtime PUBLIC Eigen3::Eigen PRIVATE OpenEXR::OpenEXRCore)
# tinygltf's header only: gltf_import.cpp compiles its implementation (see there).
target_include_directories(ikg_runtime PRIVATE
  $<TARGET_PROPERTY:TinyGLTF::TinyGLTF,INTERFACE_INCLUDE_DIRECTORIES>)

install(TARGETS ikg_runtime EXPORT ikgraphTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
