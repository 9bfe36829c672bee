# The service layer around the engine: job-spec JSON, presets, result files, job and sweep
# submissions. Shared by the
# command-line tool and the daemon. No Eigen in these headers (cpp-httplib's _res macro
# clashes with it in the daemon).
add_library(magalign_service STATIC
  spec_json.cpp
  presets.cpp
  result_files.cpp
  job_submission.cpp
  job_cost.cpp
  sweep.cpp
  frame_file.cpp
  run_driver.cpp
  lammps_run.cpp
  command.cpp
  result_folder.cpp
  csv_table.cpp
  json_path.cpp
  sweep_folder.cpp
  lammps_deck.cpp
  lammps_refusals.cpp
)
target_include_directories(magalign_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magalign_service PUBLIC magalign_core nlohmann_json::nlohmann_json)

# Pictures: frame files, the scene of a frame, the OSMesa renderer and PNG encoding. No
# Eigen in these headers either (the daemon will render).
find_package(PkgConfig REQUIRED)
find_package(PNG REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(magalign_render STATIC
  colour_map.cpp
  bitmap_font.cpp
  canvas.cpp
  plot.cpp
  scene.cpp
  png_writer.cpp
  renderer.cpp
  frame_export.cpp
  pole_figure.cpp
)
target_include_directories(magalign_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magalign_render PUBLIC magalign_service PRIVATE PkgConfig::OSMESA PNG::PNG)

add_executable(magalign cli_main.cpp)
target_compile_definitions(magalign PRIVATE MAGALIGN_VERSION="${PROJECT_VERSION}")
target_link_libraries(magalign PRIVATE magalign_service magalign_render Threads::Threads)

# The daemon: jobs (store, queue, workers, events, the render thread, users and tokens;
# no HTTP) and the REST layer on top.
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

find_package(OpenSSL REQUIRED)
add_library(magalign_jobs STATIC
  auth.cpp
  admin_cli.cpp
  rate_limiter.cpp
  request_origin.cpp
  job_store.cpp
  job_queue.cpp
  event_hub.cpp
  executor.cpp
  workers.cpp
  slurm_executor.cpp
  store_sink.cpp
  job_json.cpp
  daemon_config.cpp
  render_service.cpp
)
target_link_libraries(magalign_jobs PUBLIC magalign_service magalign_render SQLite::SQLite3 Threads::Threads
                      PRIVATE OpenSSL::Crypto)

# The OpenAPI document is kept as JSON and embedded as a string.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json MAGALIGN_OPENAPI_JSON)
configure_file(openapi_json.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_json.cpp @ONLY)

add_library(magalign_http STATIC
  http_api.cpp
  http_metrics.cpp
  http_transport.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_json.cpp
)
target_link_libraries(magalign_http PUBLIC magalign_jobs PkgConfig::HTTPLIB)

add_executable(magalignd magalignd_main.cpp)
target_compile_definitions(magalignd PRIVATE MAGALIGN_VERSION="${PROJECT_VERSION}")
target_link_libraries(magalignd PRIVATE magalign_http)
