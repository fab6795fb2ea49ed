# unfurl-mpi under mpirun: outputs byte-identical to `unfurl render` on 1, 2 and 4 ranks; faults.
# Registered only when MPI was found (apps/CMakeLists.txt builds unfurl-mpi then).
# A zarr volume over HTTP: tests/volume's loopback server (zarr_http_server.hpp), faults injected.
unfurl_test(mpi_render_test LABEL mpi SOURCES mpi_render_test.cpp LIBS unfurl_core CURL::libcurl nlohmann_json::nlohmann_json)
target_include_directories(mpi_render_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/volume)
target_compile_definitions(mpi_render_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>"
                           UNFURL_MPI_CLI="$<TARGET_FILE:unfurl-mpi>" UNFURL_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                           UNFURL_ZARR_HTTP_SERVER="${PROJECT_SOURCE_DIR}/tests/volume/zarr_http_server.py")
add_dependencies(mpi_render_test unfurl unfurl-mpi)
# The batch's assignment of jobs to ranks: plain unit tests of apps/mpi/mpi_batch.cpp (no mpirun).
unfurl_test(mpi_batch_test LABEL mpi SOURCES mpi_batch_test.cpp ${PROJECT_SOURCE_DIR}/apps/mpi/mpi_batch.cpp
            LIBS unfurl_cli_common)
target_include_directories(mpi_batch_test PRIVATE ${PROJECT_SOURCE_DIR}/apps/mpi)
