cmake_minimum_required(VERSION 3.25)
project(unfurl VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Hidden symbols by default: every library is built position independent with hidden
# visibility; only the C API (capi/include/unfurl/unfurl.h, UNFURL_API) is exported from the
# shared library. The module targets are static libraries linked into the CLI and that library.
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(UNFURL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(UNFURL_BUILD_BENCH "Build the benchmarks" ON)
option(UNFURL_BUILD_EXAMPLES "Build the C API examples (examples/c)" ON)
option(UNFURL_WERROR "Treat warnings as errors" OFF)
option(UNFURL_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang only; instruments everything with ASan+UBSan and coverage)" OFF)
set(UNFURL_SANITIZE "" CACHE STRING "Sanitizers for every target: 'address,undefined' or 'thread' (empty: none)")

# ccache, when installed, makes rebuilds of unchanged sources (another clone, another build folder)
# nearly free; it changes nothing in what is built.
option(UNFURL_CCACHE "Compile through ccache when it is installed" ON)
find_program(UNFURL_CCACHE_PROGRAM ccache)
if(UNFURL_CCACHE AND UNFURL_CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  # CCACHE_BASEDIR=/: paths are hashed relative to the build folder, so clones share entries.
  # CCACHE_SLOPPINESS: what ccache needs to cache the tests' precompiled-header users (tests/).
  set(_ccache_env CCACHE_BASEDIR=/ CCACHE_SLOPPINESS=pch_defines,time_macros)
  set(CMAKE_C_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env ${_ccache_env} ${UNFURL_CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env ${_ccache_env} ${UNFURL_CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
if(UNFURL_WERROR)
  add_compile_options(-Werror)
endif()

include(GNUInstallDirs)
include(cmake/Dependencies.cmake)
include(cmake/UnfurlModule.cmake)
include(cmake/Sanitizers.cmake)

add_subdirectory(lib)
add_subdirectory(segment)
add_subdirectory(volume)
add_subdirectory(flatten)
add_subdirectory(texture)
add_subdirectory(merge)
add_subdirectory(phantom)
add_subdirectory(capi)
add_subdirectory(apps)
include(cmake/Install.cmake)
if(UNFURL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(UNFURL_BUILD_TESTS OR UNFURL_FUZZ)
  enable_testing()
endif()
if(UNFURL_BUILD_BENCH)
  add_subdirectory(bench)  # with tests: short runs that check what each report shows (label bench)
endif()
if(UNFURL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# The fuzz harnesses (UNFURL_FUZZ), or with tests the replay executables of their seed and
# regression corpora (ctest label `fuzz`).
add_subdirectory(fuzz)
