# The engine's sources, for its library here and for the clang tree of tests/fuzz.
set(MAGALIGN_CORE_SOURCES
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
