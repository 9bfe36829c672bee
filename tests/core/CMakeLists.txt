add_executable(test_core
  test_hertz_contact.cpp
  test_dipole_dipole.cpp
  test_neighbour_grid.cpp
  test_engine.cpp
  test_simulation.cpp
  test_clump.cpp
  test_model.cpp
  test_serialize.cpp
  test_pair_loop.cpp
  test_observables.cpp
  test_physics_options.cpp
  test_run_bounds.cpp
  test_real_powders.cpp
  test_magnetization.cpp
  test_mean_field.cpp
  test_thread_team.cpp
)
target_link_libraries(test_core PRIVATE magalign_core GTest::gtest_main)
target_compile_definitions(test_core PRIVATE MAGALIGN_CORE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
gtest_discover_tests(test_core DISCOVERY_TIMEOUT 60)
