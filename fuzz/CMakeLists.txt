# Fuzz harnesses of every file reader (see docs/RELIABILITY.md).
#
# With UNFURL_FUZZ (clang): libFuzzer binaries fuzz_<reader>, and ctest tests (label `fuzz`) that
# replay the seed and regression corpora and fuzz each harness for UNFURL_FUZZ_SMOKE_SECONDS.
# In a normal build with tests: replay executables fuzz_replay_<reader> (the harness with the
# main() of replay_main.cpp) whose ctest tests run every seed and regression input under gcc.
set(UNFURL_FUZZ_SMOKE_SECONDS 3 CACHE STRING "Seconds each harness fuzzes in the fuzz build's smoke tests")

set(_fuzz_readers obj ply off stl tifxyz nrrd metaimage tiff ppm)
# C API (lib/include/unfurl/unfurl.h): its file-parsing entry points get harnesses here once it
# lands (add the name to _fuzz_readers, a fuzz_capi_*.cpp and its case below; scripts/fuzz runs
# every harness this list names).

if(NOT UNFURL_FUZZ AND NOT UNFURL_BUILD_TESTS)
  return()
endif()

add_library(unfurl_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(unfurl_fuzz_support PUBLIC unfurl_segment)

if(UNFURL_FUZZ)
  # Only the reader sources of the volume and texture modules (no OpenVDB, no render pipeline):
  # the instrumented fuzz build compiles just what the harnesses run.
  add_library(unfurl_fuzz_volume_readers STATIC
    ${PROJECT_SOURCE_DIR}/volume/src/slice_source.cpp ${PROJECT_SOURCE_DIR}/volume/src/raw_reader.cpp
    ${PROJECT_SOURCE_DIR}/volume/src/nrrd_source.cpp ${PROJECT_SOURCE_DIR}/volume/src/metaimage_source.cpp
    ${PROJECT_SOURCE_DIR}/volume/src/tiff_source.cpp)
  target_include_directories(unfurl_fuzz_volume_readers PUBLIC ${PROJECT_SOURCE_DIR}/volume/src)
  target_link_libraries(unfurl_fuzz_volume_readers PUBLIC unfurl_core
                        PRIVATE TIFF::TIFF ZLIB::ZLIB nlohmann_json::nlohmann_json)
  add_library(unfurl_fuzz_ppm STATIC ${PROJECT_SOURCE_DIR}/texture/src/ppm.cpp
                                     ${PROJECT_SOURCE_DIR}/texture/src/raster.cpp)
  target_include_directories(unfurl_fuzz_ppm PUBLIC ${PROJECT_SOURCE_DIR}/texture/include
                             ${PROJECT_SOURCE_DIR}/flatten/include ${PROJECT_SOURCE_DIR}/volume/include)
  target_link_libraries(unfurl_fuzz_ppm PUBLIC unfurl_segment unfurl_core)
  set(_fuzz_volume_libs unfurl_fuzz_volume_readers)
  set(_fuzz_ppm_libs unfurl_fuzz_ppm)
else()
  set(_fuzz_volume_libs unfurl_volume)
  set(_fuzz_ppm_libs unfurl_texture)
endif()

# unfurl_fuzz_harness(<reader> SOURCE <file> [DEFINE <macro>] LIBS ...)
function(unfurl_fuzz_harness reader)
  cmake_parse_arguments(H "" "SOURCE;DEFINE" "LIBS" ${ARGN})
  set(_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${reader})
  set(_regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${reader})
  if(UNFURL_FUZZ)
    set(_target fuzz_${reader})
    add_executable(${_target} ${H_SOURCE})
    target_link_options(${_target} PRIVATE -fsanitize=fuzzer)
  else()
    set(_target fuzz_replay_${reader})
    add_executable(${_target} ${H_SOURCE} replay_main.cpp)
  endif()
  target_link_libraries(${_target} PRIVATE unfurl_fuzz_support ${H_LIBS})
  if(H_DEFINE)
    target_compile_definitions(${_target} PRIVATE ${H_DEFINE})
  endif()
  if(UNFURL_FUZZ)
    # -runs=0: execute every input of the folders once, then stop.
    add_test(NAME fuzz_regress_${reader} COMMAND ${_target} -runs=0 -rss_limit_mb=2048 ${_corpus} ${_regressions})
    set(_work ${CMAKE_CURRENT_BINARY_DIR}/smoke/${reader})
    add_test(NAME fuzz_smoke_${reader}
             COMMAND sh -c "mkdir -p '${_work}' && exec \"$0\" -max_total_time=${UNFURL_FUZZ_SMOKE_SECONDS} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 '${_work}' '${_corpus}'"
                     $<TARGET_FILE:${_target}>)
    set_tests_properties(fuzz_regress_${reader} fuzz_smoke_${reader} PROPERTIES LABELS fuzz)
  else()
    add_test(NAME fuzz_replay_${reader} COMMAND ${_target} ${_corpus} ${_regressions})
    set_tests_properties(fuzz_replay_${reader} PROPERTIES LABELS fuzz)
  endif()
endfunction()

foreach(_format IN ITEMS obj ply off stl)
  string(SUBSTRING ${_format} 0 1 _first)
  string(SUBSTRING ${_format} 1 -1 _rest)
  string(TOUPPER ${_first} _first)
  unfurl_fuzz_harness(${_format} SOURCE fuzz_mesh.cpp DEFINE UNFURL_FUZZ_FORMAT=${_first}${_rest} LIBS unfurl_segment)
endforeach()
unfurl_fuzz_harness(tifxyz SOURCE fuzz_tifxyz.cpp LIBS unfurl_segment)
unfurl_fuzz_harness(nrrd SOURCE fuzz_volume.cpp DEFINE UNFURL_FUZZ_VOLUME=Nrrd LIBS ${_fuzz_volume_libs})
unfurl_fuzz_harness(metaimage SOURCE fuzz_volume.cpp DEFINE UNFURL_FUZZ_VOLUME=MetaImage LIBS ${_fuzz_volume_libs})
unfurl_fuzz_harness(tiff SOURCE fuzz_volume.cpp DEFINE UNFURL_FUZZ_VOLUME=Tiff LIBS ${_fuzz_volume_libs})
unfurl_fuzz_harness(ppm SOURCE fuzz_ppm.cpp LIBS ${_fuzz_ppm_libs})
if(NOT UNFURL_FUZZ)
  foreach(_reader IN ITEMS nrrd metaimage tiff)
    target_include_directories(fuzz_replay_${_reader} PRIVATE ${PROJECT_SOURCE_DIR}/volume/src)
  endforeach()
endif()

# The seed generator (its output is committed under fuzz/corpus/).
if(UNFURL_FUZZ)
  add_executable(fuzz_make_seeds make_seeds.cpp)
  target_link_libraries(fuzz_make_seeds PRIVATE unfurl_fuzz_support unfurl_segment unfurl_fuzz_ppm TIFF::TIFF ZLIB::ZLIB)
endif()
