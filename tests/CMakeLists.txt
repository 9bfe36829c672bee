include(GoogleTest)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(web)

# The body parsers under libFuzzer (clang, ASan + UBSan; built on its own in fuzz/): 60 s
# from the corpus in tests/fuzz/corpus. Skipped (77) where clang cannot link libFuzzer.
add_test(NAME fuzz_bodies COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${CMAKE_BINARY_DIR}/fuzz 60)
set_tests_properties(fuzz_bodies PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
