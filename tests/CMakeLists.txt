include(GoogleTest)

# Where the team's shared test data lives (read only; tests skip visibly when it is missing).
set(UNFURL_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test data folder")

add_library(unfurl_test_support STATIC support/test_support.cpp)
target_include_directories(unfurl_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(unfurl_test_support PUBLIC unfurl_segment GTest::gtest)
target_compile_definitions(unfurl_test_support PRIVATE UNFURL_SHARED_DATA_DIR="${UNFURL_SHARED_DATA_DIR}")

# How the tests' own code is compiled (the libraries under test keep the build's flags: what ships is
# what is tested). A test's code is compiled once and run once, so -O1 instead of the release -O3
# halves its compile time (tests/flatten/uv_map_test.cpp: 9.3 s -> 6.2 s) without slowing the
# runs, whose time is spent in the libraries. Empty for Debug builds (they keep -O0).
set(UNFURL_TEST_OPTIMIZE "$<$<CONFIG:Release,RelWithDebInfo,MinSizeRel>:-O1>")

# One precompiled header for every test executable (GoogleTest, nlohmann::json and the standard
# headers most tests use): parsed once per build instead of once per test (-1.5 to 2 s per test).
# The executables reuse it (REUSE_FROM), so they share its flags; a test whose flags must differ
# (OpenVDB's default visibility) passes NO_PCH. An executable, so that its flags are theirs (-fPIE).
add_executable(unfurl_test_pch support/test_pch.cpp)
target_link_libraries(unfurl_test_pch PRIVATE GTest::gtest nlohmann_json::nlohmann_json)
target_compile_options(unfurl_test_pch PRIVATE ${UNFURL_TEST_OPTIMIZE})
target_precompile_headers(unfurl_test_pch PRIVATE support/test_pch.hpp)

# unfurl_test(<name> LABEL <label> [COST <n>] [NO_PCH] SOURCES ... LIBS ...): one executable per
# tested source file. COST: ctest -j starts tests of a higher cost first (the long end-to-end ones, so
# they do not run alone at the end of a fresh build's first run, which has no timings yet).
function(unfurl_test name)
  cmake_parse_arguments(T "NO_PCH" "LABEL;COST" "SOURCES;LIBS" ${ARGN})
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} unfurl_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${UNFURL_TEST_OPTIMIZE})
  if(NOT T_NO_PCH)
    target_precompile_headers(${name} REUSE_FROM unfurl_test_pch)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "${T_LABEL}" COST ${T_COST})
endfunction()

add_subdirectory(core)
add_subdirectory(segment)
add_subdirectory(volume)
add_subdirectory(flatten)
add_subdirectory(texture)
add_subdirectory(merge)
add_subdirectory(phantom)
add_subdirectory(apps)
if(TARGET unfurl-mpi)
  add_subdirectory(mpi)
endif()
add_subdirectory(capi)
add_subdirectory(architecture)
