# Installation and the exported package (find_package(posemap) → posemap::posemap).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(POSEMAP_LIB_TARGETS posemap_base posemap_motion posemap_gp posemap_model posemap_maps posemap_synth posemap_lib)
# Exported names: posemap::base, posemap::motion, …, and posemap::posemap for the whole library.
foreach(t base motion gp model maps synth)
  set_target_properties(posemap_${t} PROPERTIES EXPORT_NAME ${t})
endforeach()
set_target_properties(posemap_lib PROPERTIES EXPORT_NAME posemap)

# Consumers write #include <posemap/gp/sgplvm.h>; the headers' own includes
# ("base/error.h") resolve in include/posemap, so both are on the path.
install(TARGETS ${POSEMAP_LIB_TARGETS} EXPORT posemapTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${CMAKE_INSTALL_INCLUDEDIR}/posemap)
# The headers of the library layers (the application layer is not a library
# API), without the ones private to their own folder (docs/architecture.md):
# no installed header includes them (install_example checks).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/posemap
        FILES_MATCHING PATTERN "*.h"
        PATTERN "app" EXCLUDE
        PATTERN "encoding_state.h" EXCLUDE
        PATTERN "path_tools.h" EXCLUDE
        PATTERN "training_feet.h" EXCLUDE
        PATTERN "captured.h" EXCLUDE
        PATTERN "captured_library.h" EXCLUDE)
install(TARGETS posemap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `posemap demo` looks for the samples beside the program and in ../share/posemap.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/samples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/posemap/samples
        FILES_MATCHING PATTERN "*.bvh")

set(POSEMAP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/posemap)
install(EXPORT posemapTargets NAMESPACE posemap:: DESTINATION ${POSEMAP_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/posemapConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/posemapConfig.cmake
                              INSTALL_DESTINATION ${POSEMAP_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/posemapConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/posemapConfig.cmake ${PROJECT_BINARY_DIR}/posemapConfigVersion.cmake
        DESTINATION ${POSEMAP_CMAKE_DIR})

# pkg-config: posemap.pc, relative to its own folder so a moved prefix works.
file(RELATIVE_PATH POSEMAP_PC_UP "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(${PROJECT_SOURCE_DIR}/cmake/posemap.pc.in ${PROJECT_BINARY_DIR}/posemap.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/posemap.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
