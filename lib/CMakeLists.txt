unfurl_module(NAME unfurl_core
  SOURCES
    src/atomic_file.cpp
    src/dependency_info.cpp
    src/error.cpp
    src/huge_pages.cpp
    src/image_png.cpp
    src/log.cpp
    src/pixel_font.cpp
    src/progress.cpp
    src/stream_reader.cpp
    src/tiled_exr.cpp
    src/tiled_output.cpp
    src/tiff_messages.cpp
    src/tiled_tiff.cpp
    src/version.cpp
  PUBLIC_DEPS Threads::Threads
  PRIVATE_DEPS PNG::PNG TIFF::TIFF OpenEXR::OpenEXR nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(unfurl_core PRIVATE UNFURL_VERSION_STRING="${PROJECT_VERSION}")
