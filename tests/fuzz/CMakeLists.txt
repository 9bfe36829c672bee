# The clang tree: the engine and the body parsers built on their own with clang, under
# AddressSanitizer and UndefinedBehaviorSanitizer (and libFuzzer's coverage), for two
# programs: fuzz_bodies, the libFuzzer target of the body parsers, and test_core_asan, the
# engine's unit tests. tests/fuzz/clang_tree.sh configures, builds and runs them; the main
# build does not include this folder. Clang compiles a sanitized tree in about half of
# GCC's time, which is what lets the suite afford it.
cmake_minimum_required(VERSION 3.25)
project(magalign_clang_tree LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# -O1 where the time goes (the engine, the parsers); line tables for the reports' stacks.
add_compile_options(-O1 -gline-tables-only -fno-math-errno -ffp-contract=off ${SANITIZE})
add_link_options(${SANITIZE})
# libFuzzer's coverage (it traces every comparison) only where the fuzzer looks: the
# parsers and the model they build. In the engine's loops it would cost 100 times.
set(FUZZ_COVERAGE -fsanitize=fuzzer-no-link)

include(${ROOT}/core/sources.cmake)
list(TRANSFORM MAGALIGN_CORE_SOURCES PREPEND ${ROOT}/core/)
add_library(core_asan STATIC ${MAGALIGN_CORE_SOURCES})
set_source_files_properties(${ROOT}/core/model.cpp ${ROOT}/core/clump.cpp ${ROOT}/core/size_distribution.cpp
                            PROPERTIES COMPILE_OPTIONS "${FUZZ_COVERAGE}")
target_include_directories(core_asan PUBLIC ${ROOT}/core)
target_link_libraries(core_asan PUBLIC Eigen3::Eigen Threads::Threads)

add_library(fuzz_parsers STATIC
  ${ROOT}/server/spec_json.cpp
  ${ROOT}/server/presets.cpp
  ${ROOT}/server/job_submission.cpp
  ${ROOT}/server/job_cost.cpp
  ${ROOT}/server/sweep.cpp
  ${ROOT}/server/json_path.cpp
  ${ROOT}/server/lammps_refusals.cpp
)
target_compile_options(fuzz_parsers PRIVATE ${FUZZ_COVERAGE})
target_include_directories(fuzz_parsers PUBLIC ${ROOT}/server)
target_link_libraries(fuzz_parsers PUBLIC core_asan nlohmann_json::nlohmann_json)
add_executable(fuzz_bodies fuzz_bodies.cpp)
target_compile_options(fuzz_bodies PRIVATE ${FUZZ_COVERAGE})
target_link_libraries(fuzz_bodies PRIVATE fuzz_parsers)
target_link_options(fuzz_bodies PRIVATE -fsanitize=fuzzer)

file(GLOB CORE_TESTS ${ROOT}/tests/core/test_*.cpp)
add_executable(test_core_asan ${CORE_TESTS})
target_link_libraries(test_core_asan PRIVATE core_asan GTest::gtest_main)
target_compile_definitions(test_core_asan PRIVATE MAGALIGN_CORE_FIXTURES="${ROOT}/tests/core/fixtures")
