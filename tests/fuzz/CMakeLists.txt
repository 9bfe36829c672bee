# The fuzz target of the body parsers, built on its own with clang (libFuzzer, AddressSanitizer
# and UndefinedBehaviorSanitizer) from the sources it needs. tests/fuzz/run_fuzz.sh configures,
# builds and runs it; the main build does not include this folder.
cmake_minimum_required(VERSION 3.25)
project(magalign_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-O1 -g -fno-math-errno -ffp-contract=off ${SANITIZE} -fsanitize=fuzzer-no-link)
add_link_options(${SANITIZE})

add_library(fuzz_parsers STATIC
  ${ROOT}/core/model.cpp
  ${ROOT}/core/clump.cpp
  ${ROOT}/core/size_distribution.cpp
  ${ROOT}/server/spec_json.cpp
  ${ROOT}/server/presets.cpp
  ${ROOT}/server/job_submission.cpp
  ${ROOT}/server/job_cost.cpp
  ${ROOT}/server/sweep.cpp
  ${ROOT}/server/json_path.cpp
  ${ROOT}/server/lammps_refusals.cpp
)
target_include_directories(fuzz_parsers PUBLIC ${ROOT}/core ${ROOT}/server)
target_link_libraries(fuzz_parsers PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

add_executable(fuzz_bodies fuzz_bodies.cpp)
target_link_libraries(fuzz_bodies PRIVATE fuzz_parsers)
target_link_options(fuzz_bodies PRIVATE -fsanitize=fuzzer)
