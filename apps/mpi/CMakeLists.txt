# unfurl-mpi: `unfurl render` spread over MPI ranks, and batches of renders (see docs/SCALING.md). mpi.h appears only here.
add_executable(unfurl-mpi unfurl_mpi.cpp mpi_render.cpp mpi_batch.cpp)
target_link_libraries(unfurl-mpi PRIVATE unfurl_cli_common MPI::MPI_CXX Threads::Threads)
