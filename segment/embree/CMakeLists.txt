# unfurl_embree: the internal target behind which Embree lives (device, scenes of triangle meshes,
# cancellable BVH builds). Linked PRIVATE by unfurl_segment (overlap) and unfurl_texture (the
# normal-ray tracer); its header is on no public include path and is never installed (its archive is, for static links).
add_library(unfurl_embree STATIC embree_scene.cpp)
target_include_directories(unfurl_embree PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(unfurl_embree PUBLIC embree unfurl_core)
# segment::Mesh is a plain struct (inline accessors): its header is enough, no link to unfurl_segment.
target_include_directories(unfurl_embree PRIVATE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/segment/include>)
target_compile_features(unfurl_embree PUBLIC cxx_std_20)
