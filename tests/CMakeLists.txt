include(GoogleTest)

# Where the team's shared test data lives (read only; tests skip visibly when it is missing).
set(UNFURL_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test data folder")

add_library(unfurl_test_support STATIC support/test_support.cpp)
target_include_directories(unfurl_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(unfurl_test_support PUBLIC unfurl_segment GTest::gtest)
target_compile_definitions(unfurl_test_support PRIVATE UNFURL_SHARED_DATA_DIR="${UNFURL_SHARED_DATA_DIR}")

# unfurl_test(<name> LABEL <label> [COST <n>] SOURCES ... LIBS ...): one executable per tested
# source file. COST: ctest -j starts tests of a higher cost first (the long end-to-end ones, so
# they do not run alone at the end of a fresh build's first run, which has no timings yet).
function(unfurl_test name)
  cmake_parse_arguments(T "" "LABEL;COST" "SOURCES;LIBS" ${ARGN})
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} unfurl_test_support GTest::gtest_main)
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
