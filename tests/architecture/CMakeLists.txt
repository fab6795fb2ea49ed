# The module rule of docs/ARCHITECTURE.md, checked over every #include line of the modules.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME architecture_includes
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture_includes PROPERTIES LABELS architecture)
add_test(NAME architecture_includes_self_test
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py --self-test)
set_tests_properties(architecture_includes_self_test PROPERTIES LABELS architecture)
