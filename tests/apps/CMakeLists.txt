unfurl_test(apps_cli_test LABEL apps SOURCES cli_test.cpp LIBS unfurl_segment nlohmann_json::nlohmann_json)
target_link_libraries(apps_cli_test PRIVATE unfurl_flatten)
target_compile_definitions(apps_cli_test PRIVATE UNFURL_CLI="$<TARGET_FILE:unfurl>")
add_dependencies(apps_cli_test unfurl)
