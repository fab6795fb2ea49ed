# Third-party dependencies, found the Debian 12 way (see ../shared/design/DEPENDENCIES.md).
# Prefer upstream CMake configs: Debian's OpenVDB module dir also holds FindTBB / FindOpenEXR /
# FindIlmBase modules that would otherwise shadow the real configs.
set(CMAKE_FIND_PACKAGE_PREFER_CONFIG ON)
find_package(Threads REQUIRED)
find_package(TBB 2021 CONFIG REQUIRED COMPONENTS tbb)   # TBB::tbb
find_package(Imath 3 CONFIG REQUIRED)                   # Imath::Imath
find_package(OpenEXR 3 CONFIG REQUIRED)                 # OpenEXR::OpenEXR
find_package(Eigen3 3.4 CONFIG REQUIRED)                # Eigen3::Eigen
find_package(embree 3 CONFIG REQUIRED)                  # target `embree`
find_package(nlohmann_json 3 CONFIG REQUIRED)           # nlohmann_json::nlohmann_json
find_package(TIFF 4 REQUIRED)                           # TIFF::TIFF
find_package(PNG REQUIRED)                              # PNG::PNG
find_package(ZLIB REQUIRED)                             # ZLIB::ZLIB
if(UNFURL_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)                   # GTest::gtest, GTest::gtest_main
endif()

# Debian ships no OpenVDBConfig.cmake, only FindOpenVDB.cmake in a non-default directory. Its
# FindTBB/FindOpenEXR must not shadow the configs found above, hence after them. It also sets
# BUILD_SHARED_LIBS in our scope: save and restore it.
find_path(OPENVDB_MODULE_DIR FindOpenVDB.cmake REQUIRED
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/local/lib/cmake/OpenVDB
                /usr/lib/cmake/OpenVDB /usr/lib64/cmake/OpenVDB NO_DEFAULT_PATH)
list(APPEND CMAKE_MODULE_PATH "${OPENVDB_MODULE_DIR}")
set(_unfurl_saved_shared "${BUILD_SHARED_LIBS}")
find_package(OpenVDB 10 REQUIRED COMPONENTS openvdb)    # OpenVDB::openvdb
set(BUILD_SHARED_LIBS "${_unfurl_saved_shared}")

# CHOLMOD (SuiteSparse 5.12 has no CMake config on Debian 12).
find_path(CHOLMOD_INCLUDE_DIR cholmod.h REQUIRED PATH_SUFFIXES suitesparse)
set(_unfurl_cholmod_libs)
foreach(_lib cholmod amd colamd camd ccolamd suitesparseconfig)
  find_library(UNFURL_${_lib}_LIBRARY ${_lib} REQUIRED)
  list(APPEND _unfurl_cholmod_libs ${UNFURL_${_lib}_LIBRARY})
endforeach()
add_library(unfurl_cholmod INTERFACE)
target_include_directories(unfurl_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(unfurl_cholmod INTERFACE ${_unfurl_cholmod_libs})

# Zarr: c-blosc and zstd (no CMake configs on Debian 12).
find_path(BLOSC_INCLUDE_DIR blosc.h REQUIRED)
find_library(BLOSC_LIBRARY blosc REQUIRED)
add_library(unfurl_blosc INTERFACE)
target_include_directories(unfurl_blosc SYSTEM INTERFACE ${BLOSC_INCLUDE_DIR})
target_link_libraries(unfurl_blosc INTERFACE ${BLOSC_LIBRARY})
find_path(ZSTD_INCLUDE_DIR zstd.h REQUIRED)
find_library(ZSTD_LIBRARY zstd REQUIRED)
add_library(unfurl_zstd INTERFACE)
target_include_directories(unfurl_zstd SYSTEM INTERFACE ${ZSTD_INCLUDE_DIR})
target_link_libraries(unfurl_zstd INTERFACE ${ZSTD_LIBRARY})
