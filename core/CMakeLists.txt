add_library(magalign_core STATIC
  simulation.cpp
  engine.cpp
  evaluators.cpp
  pair_loop.cpp
  observables.cpp
  model.cpp
  clump.cpp
  size_distribution.cpp
  neighbour_grid.cpp
  serialize.cpp
  records.cpp
  thread_team.cpp
)
target_include_directories(magalign_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magalign_core PUBLIC Eigen3::Eigen Threads::Threads)
