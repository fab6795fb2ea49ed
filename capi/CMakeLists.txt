# libunfurl.so: the C API of capi/include/unfurl/unfurl.h. A shared library (SOVERSION = the major
# version) with the static C++ modules linked in; only the unfurl_* functions are exported
# (hidden visibility by default, UNFURL_API on the C functions, and a version script for what the
# static modules built with default visibility bring along).
add_library(unfurl_c SHARED
  src/context.cpp
  src/flatten.cpp
  src/merge.cpp
  src/mesh.cpp
  src/phantom.cpp
  src/render.cpp
  src/render_units.cpp
  src/volume.cpp)
add_library(unfurl::unfurl_c ALIAS unfurl_c)
target_include_directories(unfurl_c
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(unfurl_c PRIVATE
  UNFURL_BUILDING_LIBRARY
  UNFURL_PROJECT_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}
  UNFURL_PROJECT_VERSION_MINOR=${PROJECT_VERSION_MINOR}
  UNFURL_PROJECT_VERSION_PATCH=${PROJECT_VERSION_PATCH}
  UNFURL_PROJECT_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(unfurl_c PRIVATE
  unfurl_phantom unfurl_merge unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core TBB::tbb nlohmann_json::nlohmann_json)
set(UNFURL_C_VERSION_SCRIPT "${CMAKE_CURRENT_SOURCE_DIR}/unfurl.map")
target_link_options(unfurl_c PRIVATE "LINKER:--version-script=${UNFURL_C_VERSION_SCRIPT}")
# Every symbol resolved at link time, except under clang's sanitizers: their runtime is linked
# into the executable, and an instrumented shared library leaves its entry points undefined.
if(NOT (UNFURL_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang"))
  target_link_options(unfurl_c PRIVATE "LINKER:--no-undefined")
endif()
set_target_properties(unfurl_c PROPERTIES
  OUTPUT_NAME unfurl
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  LINK_DEPENDS "${UNFURL_C_VERSION_SCRIPT}"
  EXPORT_NAME unfurl_c)
