# `cmake --install build --prefix P`: the binary, the detector's libraries and their public headers,
# and the CMake package, so that another project can
#   find_package(wmfc REQUIRED)                       # with -DCMAKE_PREFIX_PATH=P
#   target_link_libraries(app PRIVATE wmfc::pipeline)   # pipeline/inspection.h: docs/embedding.md
# The libraries are static; their LibTorch, OpenCV, yaml-cpp, spdlog, fmt, nlohmann-json and zlib
# dependencies are found again by wmfcConfig.cmake (all from Debian's archive).
include(CMakePackageConfigHelpers)

set(WMFC_INSTALLED_LIBRARIES
    wmfc_core wmfc_reading wmfc_models wmfc_losses wmfc_training wmfc_calibration wmfc_eval
    wmfc_pipeline)
install(TARGETS wmfc RUNTIME DESTINATION bin)
install(TARGETS wmfc_torch ${WMFC_INSTALLED_LIBRARIES} EXPORT wmfcTargets
        ARCHIVE DESTINATION lib)
foreach(lib ${WMFC_INSTALLED_LIBRARIES})
  string(REGEX REPLACE "^wmfc_" "" folder ${lib})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/ DESTINATION include/wmfc/${folder}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(EXPORT wmfcTargets NAMESPACE wmfc:: DESTINATION lib/cmake/wmfc)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/wmfcConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/wmfcConfig.cmake
                              INSTALL_DESTINATION lib/cmake/wmfc)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wmfcConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/wmfcConfig.cmake ${PROJECT_BINARY_DIR}/wmfcConfigVersion.cmake
        DESTINATION lib/cmake/wmfc)
