cmake_minimum_required(VERSION 3.25)
project(magalign VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Results must not depend on the build machine: no -march=native, no fast-math.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# sqrt without errno lets the pair kernels vectorise; it changes no result. No fused
# multiply-add anywhere, so that the kernels' run-time clones (AVX-512, AVX2, default) give
# the same bits.
add_compile_options(-fno-math-errno -ffp-contract=off)
add_compile_options(-Wall -Wextra)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(core)
add_subdirectory(server)

# The dashboard's assets: npm packages from package-lock.json, uPlot and three.js into web/vendor/
# (both gitignored; docs/dashboard.md).
find_program(NPM_EXECUTABLE npm REQUIRED)
set(WEB_VENDOR ${PROJECT_SOURCE_DIR}/web/vendor)
set(WEB_VENDOR_FILES ${WEB_VENDOR}/uPlot.esm.js ${WEB_VENDOR}/uPlot.min.css ${WEB_VENDOR}/three.module.js
  ${WEB_VENDOR}/three.core.js ${WEB_VENDOR}/OrbitControls.js)
add_custom_command(OUTPUT ${WEB_VENDOR_FILES}
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/web-assets.sh
  DEPENDS ${PROJECT_SOURCE_DIR}/package-lock.json ${PROJECT_SOURCE_DIR}/scripts/web-assets.sh
  COMMENT "npm ci and web/vendor/")
add_custom_target(web_assets ALL DEPENDS ${WEB_VENDOR_FILES})

option(MAGALIGN_TESTS "Build the tests" ON)
if(MAGALIGN_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

option(MAGALIGN_BENCH "Build the benchmarks" ON)
if(MAGALIGN_BENCH)
  add_subdirectory(bench)
endif()
