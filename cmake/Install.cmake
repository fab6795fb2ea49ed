# `cmake --install`: the C API (libunfurl.so + unfurl/unfurl.h), the CLI, the C++ modules (static
# libraries + their headers), the CMake package (find_package(unfurl): unfurl::unfurl_c always,
# unfurl::unfurl with COMPONENTS CXX) and unfurl.pc for pkg-config (the C API).
include(CMakePackageConfigHelpers)

set(UNFURL_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/unfurl")

# The C API: a shared library needing nothing from the consumer but its header.
install(TARGETS unfurl_c EXPORT unfurlCTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT c
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT c
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT c)
install(FILES ${PROJECT_SOURCE_DIR}/lib/include/unfurl/unfurl.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/unfurl
        COMPONENT c)
install(EXPORT unfurlCTargets NAMESPACE unfurl:: DESTINATION ${UNFURL_CMAKE_DIR} COMPONENT c)

# The CLI.
install(TARGETS unfurl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)

# The C++ library: the static modules and one interface target over them (unfurl::unfurl). Their
# third-party dependencies are found again by unfurlConfig.cmake when CXX is asked for.
add_library(unfurl_cxx INTERFACE)
target_link_libraries(unfurl_cxx INTERFACE unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core)
set_target_properties(unfurl_cxx PROPERTIES EXPORT_NAME unfurl)
set_target_properties(unfurl_cholmod PROPERTIES EXPORT_NAME cholmod)
set_target_properties(unfurl_blosc PROPERTIES EXPORT_NAME blosc)
set_target_properties(unfurl_zstd PROPERTIES EXPORT_NAME zstd)
install(TARGETS unfurl_cxx unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core unfurl_cholmod
        unfurl_blosc unfurl_zstd
        EXPORT unfurlCxxTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT cxx)
foreach(_module lib volume segment flatten texture)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${_module}/include/unfurl DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          COMPONENT cxx FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(EXPORT unfurlCxxTargets NAMESPACE unfurl:: DESTINATION ${UNFURL_CMAKE_DIR} COMPONENT cxx)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/unfurlConfig.cmake.in
  ${PROJECT_BINARY_DIR}/unfurlConfig.cmake INSTALL_DESTINATION ${UNFURL_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/unfurlConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/unfurlConfig.cmake ${PROJECT_BINARY_DIR}/unfurlConfigVersion.cmake
        DESTINATION ${UNFURL_CMAKE_DIR} COMPONENT c)

# pkg-config: relocatable (the prefix is found from the .pc file's own folder).
file(RELATIVE_PATH UNFURL_PC_TO_PREFIX "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
string(REGEX REPLACE "/$" "" UNFURL_PC_TO_PREFIX "${UNFURL_PC_TO_PREFIX}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/unfurl.pc.in ${PROJECT_BINARY_DIR}/unfurl.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/unfurl.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT c)
