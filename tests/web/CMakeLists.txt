# Browser tests of the dashboard (web/): Debian's chromium driven by playwright-core (from
# node_modules, installed by the web_assets target) against the real magalignd on loopback.
# Screenshots of every view land in build/test-artifacts/web/.
find_program(NODE_EXECUTABLE node REQUIRED)
foreach(name dashboard_jobs dashboard_session dashboard_sweeps dashboard_auth dashboard_viewer)
  add_test(NAME web_${name} COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.mjs)
  set_tests_properties(web_${name} PROPERTIES TIMEOUT 120 ENVIRONMENT
    "MAGALIGND=$<TARGET_FILE:magalignd>;WEB_ROOT=${PROJECT_SOURCE_DIR}/web;ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts/web")
endforeach()
