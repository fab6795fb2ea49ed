# The packaging tests (cmake -P): MODE=install installs the build into PREFIX and checks the layout;
# MODE=find_package (CXX=ON for the C++ library too) and MODE=pkg_config build the consumer in
# SOURCE_DIR against PREFIX in WORK and run it.
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " command "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${command}\n${out}\n${err}")
  endif()
  set(OUT "${out}" PARENT_SCOPE)
endfunction()

function(expect_output text)
  string(FIND "${OUT}" "${text}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "expected '${text}' in the output:\n${OUT}")
  endif()
endfunction()

if(MODE STREQUAL "install")
  file(REMOVE_RECURSE "${PREFIX}")
  run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${PREFIX}")
  foreach(file include/unfurl/unfurl.h include/unfurl/segment/mesh.hpp ${LIBDIR}/libunfurl.so
               ${LIBDIR}/libunfurl.so.0 ${LIBDIR}/libunfurl_segment.a bin/unfurl
               ${LIBDIR}/cmake/unfurl/unfurlConfig.cmake ${LIBDIR}/cmake/unfurl/unfurlConfigVersion.cmake
               ${LIBDIR}/cmake/unfurl/unfurlCTargets.cmake ${LIBDIR}/cmake/unfurl/unfurlCxxTargets.cmake
               ${LIBDIR}/pkgconfig/unfurl.pc)
    if(NOT EXISTS "${PREFIX}/${file}")
      message(FATAL_ERROR "cmake --install did not install ${file}")
    endif()
  endforeach()
  run("${PREFIX}/bin/unfurl" version)
  expect_output("unfurl ")
elseif(MODE STREQUAL "find_package")
  file(REMOVE_RECURSE "${WORK}")
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}" -B "${WORK}" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
      "-DCMAKE_PREFIX_PATH=${PREFIX}" "-DCMAKE_C_COMPILER=${C_COMPILER}" "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}"
      "-DCONSUMER_CXX=${CXX}")
  file(STRINGS "${WORK}/CMakeCache.txt" found REGEX "^unfurl_DIR:")
  if(NOT found STREQUAL "unfurl_DIR:PATH=${PREFIX}/${LIBDIR}/cmake/unfurl")
    message(FATAL_ERROR "find_package(unfurl) found '${found}', not the installed tree ${PREFIX}")
  endif()
  run(${CMAKE_COMMAND} --build "${WORK}")
  run("${WORK}/consumer_c")
  expect_output("L2 1.000000")
  if(CXX)
    run("${WORK}/consumer_cxx")
    expect_output("disk, flattened 4.000 x 3.000")
  endif()
elseif(MODE STREQUAL "pkg_config")
  file(REMOVE_RECURSE "${WORK}")
  file(MAKE_DIRECTORY "${WORK}")
  set(ENV{PKG_CONFIG_PATH} "${PREFIX}/${LIBDIR}/pkgconfig")
  run(pkg-config --modversion unfurl)
  expect_output("${VERSION}")
  run(pkg-config --cflags unfurl)
  separate_arguments(cflags UNIX_COMMAND "${OUT}")
  run(pkg-config --libs unfurl)
  separate_arguments(libs UNIX_COMMAND "${OUT}")
  run("${C_COMPILER}" -std=c99 -Wall -Wextra -pedantic -Werror ${cflags} "${SOURCE_DIR}/consumer.c" -o
      "${WORK}/consumer" ${libs} "-Wl,-rpath,${PREFIX}/${LIBDIR}")
  run("${WORK}/consumer")
  expect_output("L2 1.000000")
else()
  message(FATAL_ERROR "unknown MODE '${MODE}'")
endif()
