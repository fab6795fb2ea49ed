# The C API (libunfurl.so): the GoogleTest suites call it through unfurl/unfurl.h only (C++ helpers
# of the test support build the inputs); further tests check the exported symbols, build the C
# example, run the Python client and consumers of an installed tree.
function(unfurl_capi_test name source)
  unfurl_test(${name} LABEL capi SOURCES ${source} LIBS unfurl_c ${ARGN})
endfunction()
unfurl_capi_test(capi_context_test context_test.cpp)
unfurl_capi_test(capi_volume_test volume_test.cpp)
unfurl_capi_test(capi_mesh_test mesh_test.cpp)
unfurl_capi_test(capi_flatten_test flatten_test.cpp unfurl_flatten)  # the library path, to compare
unfurl_capi_test(capi_render_test render_test.cpp unfurl_core)
unfurl_capi_test(capi_merge_test merge_test.cpp nlohmann_json::nlohmann_json)
unfurl_capi_test(capi_phantom_test phantom_test.cpp)

# Only unfurl_* symbols exported (nm -D), SONAME libunfurl.so.<major>.
add_test(NAME capi_exports
  COMMAND ${CMAKE_COMMAND} -DLIBRARY=$<TARGET_FILE:unfurl_c> -DNM=${CMAKE_NM} -DOBJDUMP=${CMAKE_OBJDUMP}
          -DSOVERSION=${PROJECT_VERSION_MAJOR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.cmake)
set_tests_properties(capi_exports PROPERTIES LABELS capi)

# The C example, compiled as C (examples/c), runs phantom → flatten → render and prints the metrics.
if(TARGET unfurl_example_c)
  add_test(NAME capi_example_c COMMAND unfurl_example_c ${CMAKE_CURRENT_BINARY_DIR}/example_c.tif)
  set_tests_properties(capi_example_c PROPERTIES PASS_REGULAR_EXPRESSION "metrics: L2 1\\.0000" LABELS capi)
endif()

# The Python ctypes client and the consumers of an installed tree load libunfurl.so into programs
# that are not instrumented: not in sanitizer builds (the GoogleTest suites above are their tests
# there).
if(NOT UNFURL_SANITIZE STREQUAL "")
  message(STATUS "unfurl: sanitizer build: the C API's Python client and install tests are not run")
  return()
endif()

# The Python ctypes client, with the system python3.
find_program(UNFURL_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT UNFURL_SYSTEM_PYTHON3)
  find_program(UNFURL_SYSTEM_PYTHON3 python3 REQUIRED)
endif()
add_test(NAME capi_python
  COMMAND ${UNFURL_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/examples/python/test_unfurl.py)
set_tests_properties(capi_python PROPERTIES ENVIRONMENT "UNFURL_LIBRARY=$<TARGET_FILE:unfurl_c>")
# examples/python/render_units.py: a render's units mapped over two worker processes equal a one-call render.
add_test(NAME capi_python_render_units
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/render_units_example.sh $<TARGET_FILE:unfurl> ${UNFURL_SYSTEM_PYTHON3}
          ${PROJECT_SOURCE_DIR}/examples/python/render_units.py)
set_tests_properties(capi_python_render_units PROPERTIES ENVIRONMENT "UNFURL_LIBRARY=$<TARGET_FILE:unfurl_c>")

# Packaging: install the build into a prefix inside the build folder, then build consumers against it.
set(_install_args -DBUILD_DIR=${CMAKE_BINARY_DIR} -DPREFIX=${CMAKE_BINARY_DIR}/capi-install/prefix
    -DLIBDIR=${CMAKE_INSTALL_LIBDIR} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DGENERATOR=${CMAKE_GENERATOR}
    -DC_COMPILER=${CMAKE_C_COMPILER} -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DVERSION=${PROJECT_VERSION})
set(_install_script ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
add_test(NAME capi_install COMMAND ${CMAKE_COMMAND} -DMODE=install ${_install_args} -P ${_install_script})
add_test(NAME capi_install_find_package_c
  COMMAND ${CMAKE_COMMAND} -DMODE=find_package -DCXX=OFF -DWORK=${CMAKE_BINARY_DIR}/capi-install/find-package-c
          ${_install_args} -P ${_install_script})
add_test(NAME capi_install_find_package_cxx
  COMMAND ${CMAKE_COMMAND} -DMODE=find_package -DCXX=ON -DWORK=${CMAKE_BINARY_DIR}/capi-install/find-package-cxx
          ${_install_args} -P ${_install_script})
add_test(NAME capi_install_pkg_config
  COMMAND ${CMAKE_COMMAND} -DMODE=pkg_config -DWORK=${CMAKE_BINARY_DIR}/capi-install/pkg-config
          ${_install_args} -P ${_install_script})
set_tests_properties(capi_install PROPERTIES FIXTURES_SETUP capi_installed)
set_tests_properties(capi_install_find_package_c capi_install_find_package_cxx capi_install_pkg_config
                     PROPERTIES FIXTURES_REQUIRED capi_installed)
set_tests_properties(capi_python capi_install capi_install_find_package_c
                     capi_install_find_package_cxx capi_install_pkg_config PROPERTIES LABELS capi)
