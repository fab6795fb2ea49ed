unfurl_test(apps_cli_test LABEL apps COST 100 SOURCES cli_test.cpp LIBS unfurl_segment nlohmann_json::nlohmann_json)
target_link_libraries(apps_cli_test PRIVATE unfurl_flatten)
target_compile_definitions(apps_cli_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>")
add_dependencies(apps_cli_test unfurl)

# The malformed-input corpus and the fault tests run the CLI too.
unfurl_test(apps_cli_malformed_test LABEL apps SOURCES cli_malformed_test.cpp LIBS unfurl_segment)
target_compile_definitions(apps_cli_malformed_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>"
                           UNFURL_MALFORMED_DIR="${PROJECT_SOURCE_DIR}/tests/data/malformed")
add_dependencies(apps_cli_malformed_test unfurl)
unfurl_test(apps_cli_faults_test LABEL apps COST 100 SOURCES cli_faults_test.cpp LIBS unfurl_segment)
target_compile_definitions(apps_cli_faults_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>")
add_dependencies(apps_cli_faults_test unfurl)
# OME-Zarr outputs of ingest and render, read by zarr-python.
unfurl_test(apps_cli_zarr_test LABEL apps SOURCES cli_zarr_test.cpp LIBS unfurl_segment nlohmann_json::nlohmann_json)
target_compile_definitions(apps_cli_zarr_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>")
# render / info on a zarr store written by zarr-python (tests/apps/cli_zarr_data.py).
# Also over HTTP: tests/volume's loopback server (zarr_http_server.hpp) and --cache-dir.
unfurl_test(apps_cli_zarr_read_test LABEL apps SOURCES cli_zarr_read_test.cpp
            LIBS unfurl_core CURL::libcurl nlohmann_json::nlohmann_json)
target_include_directories(apps_cli_zarr_read_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/volume)
target_compile_definitions(apps_cli_zarr_read_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>"
                           UNFURL_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                           UNFURL_ZARR_HTTP_SERVER="${PROJECT_SOURCE_DIR}/tests/volume/zarr_http_server.py")
add_dependencies(apps_cli_zarr_read_test unfurl)
add_dependencies(apps_cli_zarr_test unfurl)
# Issue 16: tifxyz scales as VC3D writes them, and reports that say what ran.
unfurl_test(apps_cli_reports_test LABEL apps SOURCES cli_reports_test.cpp LIBS unfurl_segment nlohmann_json::nlohmann_json)
target_compile_definitions(apps_cli_reports_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>")
add_dependencies(apps_cli_reports_test unfurl)
