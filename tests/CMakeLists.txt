include(GoogleTest)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(web)

# The clang tree (tests/fuzz/clang_tree.sh): the engine and the body parsers built again by
# clang under ASan + UBSan; then the engine's unit tests in it, and the body parsers under
# libFuzzer for 60 s from the corpus in tests/fuzz/corpus. Skipped (77) where clang cannot
# link libFuzzer.
add_test(NAME clang_tree_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/clang_tree.sh build ${CMAKE_BINARY_DIR}/clang)
add_test(NAME asan_core_units COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/clang_tree.sh units ${CMAKE_BINARY_DIR}/clang)
add_test(NAME fuzz_bodies COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/clang_tree.sh fuzz ${CMAKE_BINARY_DIR}/clang 60)
set_tests_properties(clang_tree_build PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 FIXTURES_SETUP clang_tree)
set_tests_properties(asan_core_units fuzz_bodies PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 FIXTURES_REQUIRED clang_tree)

# The daemon's tests again under sanitizers, each in a build folder of its own at -O1
# (scripts/sanitize.sh): "asan" ASan + UBSan (the unit tests, and this build's end-to-end
# tests against an ASan magalignd), "tsan" TSan (queue, workers, event hub, store); a list
# for both. Each compiles what it runs again, with both cores: RUN_SERIAL keeps the timed
# end-to-end tests from running beside it. scripts/test.sh (the suite of CI) runs "tsan";
# their cost is in docs/VALIDATION.md, "Under sanitizers".
set(MAGALIGN_SANITIZE_TESTS "" CACHE STRING "Run the daemon's tests again under sanitizers: asan, tsan or asan;tsan")
if(MAGALIGN_SANITIZE_TESTS STREQUAL "ON")
  set(MAGALIGN_SANITIZE_TESTS "asan;tsan")
endif()
if("asan" IN_LIST MAGALIGN_SANITIZE_TESTS AND TARGET test_daemon)
  add_test(NAME sanitize_asan COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh asan ${CMAKE_BINARY_DIR}/asan
                                      $<TARGET_FILE:test_daemon>)
  set_tests_properties(sanitize_asan PROPERTIES TIMEOUT 2400 RUN_SERIAL TRUE)
endif()
if("tsan" IN_LIST MAGALIGN_SANITIZE_TESTS)
  add_test(NAME sanitize_tsan COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh tsan ${CMAKE_BINARY_DIR}/tsan)
  set_tests_properties(sanitize_tsan PROPERTIES TIMEOUT 2400 RUN_SERIAL TRUE)
endif()
