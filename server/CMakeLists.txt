# The service layer around the engine: job-spec JSON, presets, result files. Shared by the
# command-line tool and the daemon. No Eigen in these headers (cpp-httplib's _res macro
# clashes with it in the daemon).
add_library(magalign_service STATIC
  spec_json.cpp
  presets.cpp
  result_files.cpp
)
target_include_directories(magalign_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magalign_service PUBLIC magalign_core nlohmann_json::nlohmann_json)

add_executable(magalign cli_main.cpp)
target_compile_definitions(magalign PRIVATE MAGALIGN_VERSION="${PROJECT_VERSION}")
target_link_libraries(magalign PRIVATE magalign_service Threads::Threads)
