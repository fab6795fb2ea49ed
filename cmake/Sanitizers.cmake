# Sanitizer and fuzzing instrumentation for every target (see docs/RELIABILITY.md).
#
# UNFURL_SANITIZE=address,undefined | thread: compile and link everything with those sanitizers
# (scripts/test-sanitizers uses a separate build folder for each). UNFURL_FUZZ=ON (clang only)
# adds libFuzzer's coverage instrumentation and ASan+UBSan to every target, so the libraries the
# harnesses in fuzz/ link are instrumented too (scripts/fuzz builds only the harnesses).
if(UNFURL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "UNFURL_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
  endif()
  if(UNFURL_SANITIZE STREQUAL "")
    set(UNFURL_SANITIZE "address,undefined")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(NOT UNFURL_SANITIZE STREQUAL "")
  if(NOT UNFURL_SANITIZE MATCHES "^(address,undefined|undefined,address|address|undefined|thread)$")
    message(FATAL_ERROR "UNFURL_SANITIZE must be 'address,undefined', 'address', 'undefined' or 'thread', got '${UNFURL_SANITIZE}'")
  endif()
  # -fno-sanitize-recover: a UBSan finding fails the run instead of printing and going on.
  # -g1: line tables for symbolized reports, without the full debug info of the OpenVDB-heavy TUs.
  add_compile_options(-fsanitize=${UNFURL_SANITIZE} -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=${UNFURL_SANITIZE})
  if(UNFURL_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
    if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      add_compile_options(-fsanitize-ignorelist=${CMAKE_CURRENT_LIST_DIR}/ubsan-ignorelist.txt)
    endif()
  endif()
endif()
