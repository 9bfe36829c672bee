include(GoogleTest)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(web)

# The body parsers under libFuzzer (clang, ASan + UBSan; built on its own in fuzz/): 60 s
# from the corpus in tests/fuzz/corpus. Skipped (77) where clang cannot link libFuzzer.
add_test(NAME fuzz_bodies COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${CMAKE_BINARY_DIR}/fuzz 60)
set_tests_properties(fuzz_bodies PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# The daemon's tests again under sanitizers, each in a build folder of its own at -O1
# (scripts/sanitize.sh): ASan + UBSan (unit tests, and this build's end-to-end tests against
# an ASan magalignd) and TSan (queue, workers, event hub, store). Each compiles what it runs
# again, with both cores: RUN_SERIAL keeps the timed end-to-end tests from running beside
# it. scripts/test.sh (the suite of CI) turns them on; their cost is in docs/VALIDATION.md,
# "Under sanitizers".
option(MAGALIGN_SANITIZE_TESTS "Run the daemon's tests again under ASan+UBSan and TSan" OFF)
if(MAGALIGN_SANITIZE_TESTS AND TARGET test_daemon)
  add_test(NAME sanitize_asan COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh asan ${CMAKE_BINARY_DIR}/asan
                                      $<TARGET_FILE:test_daemon>)
  set_tests_properties(sanitize_asan PROPERTIES TIMEOUT 1500 RUN_SERIAL TRUE)
endif()
if(MAGALIGN_SANITIZE_TESTS)
  add_test(NAME sanitize_tsan COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh tsan ${CMAKE_BINARY_DIR}/tsan)
  set_tests_properties(sanitize_tsan PROPERTIES TIMEOUT 1500 RUN_SERIAL TRUE)
endif()
