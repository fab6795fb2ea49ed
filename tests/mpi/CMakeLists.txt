# unfurl-mpi under mpirun: outputs byte-identical to `unfurl render` on 1, 2 and 4 ranks; faults.
# Registered only when MPI was found (apps/CMakeLists.txt builds unfurl-mpi then).
unfurl_test(mpi_render_test LABEL mpi SOURCES mpi_render_test.cpp LIBS unfurl_core)
target_compile_definitions(mpi_render_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>"
                           UNFURL_MPI_CLI="$<TARGET_FILE:unfurl-mpi>" UNFURL_MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(mpi_render_test unfurl unfurl-mpi)
