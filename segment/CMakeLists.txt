add_subdirectory(embree)
unfurl_module(NAME unfurl_segment
  SOURCES
    src/cleanup.cpp
    src/diagnostics.cpp
    src/io.cpp
    src/mesh.cpp
    src/normals.cpp
    src/obj_io.cpp
    src/off_io.cpp
    src/overlap.cpp
    src/repair.cpp
    src/repair_report.cpp
    src/ply_io.cpp
    src/stl_io.cpp
    src/topology.cpp
    src/tifxyz_io.cpp
  PUBLIC_DEPS unfurl_core
  PRIVATE_DEPS unfurl_embree TIFF::TIFF nlohmann_json::nlohmann_json TBB::tbb)
