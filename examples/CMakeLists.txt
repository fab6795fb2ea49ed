# Clients of the C API: examples/c (compiled as C99) and examples/python (ctypes; run by the tests).
add_executable(unfurl_example_c c/phantom_pipeline.c)
set_target_properties(unfurl_example_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                                                  LINKER_LANGUAGE C)
target_compile_options(unfurl_example_c PRIVATE -pedantic)
target_link_libraries(unfurl_example_c PRIVATE unfurl_c)
