# Fuzz harnesses of every file reader (see docs/RELIABILITY.md).
#
# With UNFURL_FUZZ (clang): libFuzzer binaries fuzz_<reader>, and ctest tests (label `fuzz`) that
# replay the seed and regression corpora and fuzz each harness for UNFURL_FUZZ_SMOKE_SECONDS.
# In a normal build with tests: replay executables fuzz_replay_<reader> (the harness with the
# main() of replay_main.cpp) whose ctest tests run every seed and regression input under gcc.
set(UNFURL_FUZZ_SMOKE_SECONDS 3 CACHE STRING "Seconds each harness fuzzes in the fuzz build's smoke tests")

# Every harness (scripts/fuzz fuzzes the ones this list names). capi_mesh and capi_volume: the C
# API's file-parsing entry points (unfurl_mesh_load, unfurl_volume_open, unfurl_volume_ingest),
# seeded from the readers' corpora (_fuzz_seeds_<harness>) and their own.
set(_fuzz_readers obj ply off stl tifxyz nrrd metaimage tiff ppm capi_mesh capi_volume zarr)
set(_fuzz_seeds_capi_mesh obj ply off stl tifxyz)
set(_fuzz_seeds_capi_volume nrrd metaimage tiff)

if(NOT UNFURL_FUZZ AND NOT UNFURL_BUILD_TESTS)
  return()
endif()

add_library(unfurl_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(unfurl_fuzz_support PUBLIC unfurl_segment)

# unfurl_fuzz_harness(<reader> SOURCE <file> [DEFINE <macro>] LIBS ... [INCLUDES ...])
function(unfurl_fuzz_harness reader)
  cmake_parse_arguments(H "" "SOURCE;DEFINE" "LIBS;INCLUDES" ${ARGN})
  set(_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${reader})
  foreach(_seeds IN LISTS _fuzz_seeds_${reader})
    list(APPEND _corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${_seeds})
  endforeach()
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
  target_include_directories(${_target} PRIVATE ${H_INCLUDES})
  if(H_DEFINE)
    target_compile_definitions(${_target} PRIVATE ${H_DEFINE})
  endif()
  if(UNFURL_FUZZ)
    # -runs=0: execute every input of the folders once, then stop.
    add_test(NAME fuzz_regress_${reader} COMMAND ${_target} -runs=0 -rss_limit_mb=2048 ${_corpus} ${_regressions})
    set(_work ${CMAKE_CURRENT_BINARY_DIR}/smoke/${reader})
    list(JOIN _corpus "' '" _seed_dirs)
    add_test(NAME fuzz_smoke_${reader}
             COMMAND sh -c "mkdir -p '${_work}' && exec \"$0\" -max_total_time=${UNFURL_FUZZ_SMOKE_SECONDS} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 '${_work}' '${_seed_dirs}'"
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
foreach(_format IN ITEMS Nrrd MetaImage Tiff)
  string(TOLOWER ${_format} _reader)
  unfurl_fuzz_harness(${_reader} SOURCE fuzz_volume.cpp DEFINE UNFURL_FUZZ_VOLUME=${_format} LIBS unfurl_volume
                      INCLUDES ${PROJECT_SOURCE_DIR}/volume/src)
endforeach()
unfurl_fuzz_harness(ppm SOURCE fuzz_ppm.cpp LIBS unfurl_texture)
unfurl_fuzz_harness(zarr SOURCE fuzz_zarr.cpp LIBS unfurl_volume INCLUDES ${PROJECT_SOURCE_DIR}/volume/src)
unfurl_fuzz_harness(capi_mesh SOURCE fuzz_capi.cpp DEFINE UNFURL_FUZZ_CAPI=Mesh LIBS unfurl_c)
unfurl_fuzz_harness(capi_volume SOURCE fuzz_capi.cpp DEFINE UNFURL_FUZZ_CAPI=Volume LIBS unfurl_c)

# The seed generator (its output is committed under fuzz/corpus/).
if(UNFURL_FUZZ)
  add_executable(fuzz_make_seeds make_seeds.cpp)
  target_link_libraries(fuzz_make_seeds PRIVATE unfurl_fuzz_support unfurl_segment unfurl_texture TIFF::TIFF ZLIB::ZLIB)
endif()
