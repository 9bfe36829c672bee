add_executable(test_server
  test_spec_json.cpp
  test_presets.cpp
  test_result_files.cpp
)
target_link_libraries(test_server PRIVATE magalign_service GTest::gtest_main)
gtest_discover_tests(test_server)
