add_executable(test_server
  test_spec_json.cpp
  test_presets.cpp
  test_result_files.cpp
  test_regression.cpp
  test_run_driver.cpp
  test_text_helpers.cpp
)
target_link_libraries(test_server PRIVATE magalign_service GTest::gtest_main)
target_compile_definitions(test_server PRIVATE MAGALIGN_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
gtest_discover_tests(test_server)

# The command-line tool driven from outside (exit codes, files, interrupt and resume).
add_test(NAME cli_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:magalign>)

# magalignd end to end: the real daemon on a free loopback port with a temporary database,
# driven over HTTP against docs/api.md, and what `magalign render` draws, read back from
# its pixels. Only where the daemon target exists.
if(TARGET magalignd)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(E2E_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(test_daemon
    test_daemon_jobs.cpp
    test_daemon_errors.cpp
    test_daemon_restart.cpp
    test_daemon_service.cpp
    test_daemon_snapshots.cpp
    test_daemon_frames.cpp
    test_daemon_sweeps.cpp
    test_daemon_auth.cpp
    test_daemon_transport.cpp
    test_daemon_faults.cpp
    test_render_cli_pictures.cpp
    test_daemon_cost.cpp
    test_daemon_backlog.cpp
    test_daemon_crash_retries.cpp
    # The colour map alone (plain data, no core headers): picture_pixels.hpp reads the
    # pictures' spheres back through it.
    ${PROJECT_SOURCE_DIR}/server/colour_map.cpp
  )
  target_include_directories(test_daemon PRIVATE ${PROJECT_SOURCE_DIR}/server)
  target_compile_definitions(test_daemon PRIVATE
    MAGALIGND_PATH="$<TARGET_FILE:magalignd>"
    MAGALIGN_CLI_PATH="$<TARGET_FILE:magalign>")
  find_package(PNG REQUIRED)
  find_package(SQLite3 REQUIRED)  # the fault tests lock the daemon's database from outside
  target_link_libraries(test_daemon PRIVATE PkgConfig::E2E_HTTPLIB nlohmann_json::nlohmann_json PNG::PNG
                        SQLite::SQLite3 GTest::gtest_main Threads::Threads)
  add_dependencies(test_daemon magalignd magalign)
  gtest_discover_tests(test_daemon DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

  # The Slurm executor against a real one-node Slurm the test starts on loopback and stops
  # (root, slurm-wlm and munge): one test process, so one cluster serves every test.
  add_executable(test_daemon_slurm test_daemon_slurm.cpp)
  target_include_directories(test_daemon_slurm PRIVATE ${PROJECT_SOURCE_DIR}/server)
  target_compile_definitions(test_daemon_slurm PRIVATE
    MAGALIGND_PATH="$<TARGET_FILE:magalignd>"
    MAGALIGN_CLI_PATH="$<TARGET_FILE:magalign>")
  target_link_libraries(test_daemon_slurm PRIVATE PkgConfig::E2E_HTTPLIB nlohmann_json::nlohmann_json
                        GTest::gtest_main Threads::Threads)
  add_dependencies(test_daemon_slurm magalignd magalign)
  add_test(NAME daemon_slurm COMMAND test_daemon_slurm)
  set_tests_properties(daemon_slurm PROPERTIES TIMEOUT 600)
endif()

# The daemon's parts without HTTP: store, queue, workers, tokens, request bodies and flags.
find_package(SQLite3 REQUIRED)
add_executable(test_jobs
  test_auth.cpp
  test_job_store.cpp
  test_job_queue.cpp
  test_workers.cpp
  test_job_submission.cpp
  test_render_service.cpp
  test_sweep.cpp
  test_slurm_executor.cpp
  test_job_cost.cpp
  test_crash_retries.cpp
)
find_package(PNG REQUIRED)
target_link_libraries(test_jobs PRIVATE magalign_jobs SQLite::SQLite3 PNG::PNG GTest::gtest_main)
gtest_discover_tests(test_jobs PROPERTIES TIMEOUT 120)

# The REST layer's route table against openapi.json and the route headings of docs/api.md.
add_executable(test_http test_http_routes.cpp)
target_compile_definitions(test_http PRIVATE MAGALIGN_API_DOC="${PROJECT_SOURCE_DIR}/docs/api.md")
target_link_libraries(test_http PRIVATE magalign_http GTest::gtest_main)
gtest_discover_tests(test_http)

# Pictures: colour map, font, frame files, scenes, the OSMesa renderer and PNG; then
# `magalign render` on a tiny run, driven from outside.
find_package(PNG REQUIRED)
add_executable(test_renderer test_renderer.cpp test_plot.cpp test_pole_figure.cpp test_frame_export.cpp)
target_link_libraries(test_renderer PRIVATE magalign_render PNG::PNG GTest::gtest_main Threads::Threads)
gtest_discover_tests(test_renderer DISCOVERY_TIMEOUT 60)
add_test(NAME cli_render COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.sh $<TARGET_FILE:magalign>)
# Frame exports read back by VTK (python3-vtk9) and LAMMPS (lmp); pole figures from the CLI.
add_test(NAME cli_frame_exports COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_frame_readers.sh $<TARGET_FILE:magalign>)

# The LAMMPS bridge: data files in and out, and stage 2 of one bed in both codes (needs
# Debian's lmp: scripts/install-deps.sh).
add_executable(test_lammps test_lammps.cpp)
target_link_libraries(test_lammps PRIVATE magalign_service GTest::gtest_main)
gtest_discover_tests(test_lammps PROPERTIES TIMEOUT 300)
