unfurl_module(NAME unfurl_phantom
  SOURCES
    src/demo.cpp
    src/write_phantom.cpp
    src/phantom_slices.cpp
    src/phantom_volume.cpp
    src/sheet.cpp
    src/text_layout.cpp
  PUBLIC_DEPS unfurl_merge unfurl_texture unfurl_flatten unfurl_volume unfurl_segment unfurl_core
  PRIVATE_DEPS TBB::tbb nlohmann_json::nlohmann_json)
