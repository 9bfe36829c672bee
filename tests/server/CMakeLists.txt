add_executable(test_server
  test_spec_json.cpp
  test_presets.cpp
  test_result_files.cpp
)
target_link_libraries(test_server PRIVATE magalign_service GTest::gtest_main)
gtest_discover_tests(test_server)

# The command-line tool driven from outside (exit codes, files, interrupt and resume).
add_test(NAME cli_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:magalign>)
