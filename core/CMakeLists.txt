include(sources.cmake)
add_library(magalign_core STATIC ${MAGALIGN_CORE_SOURCES})
target_include_directories(magalign_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magalign_core PUBLIC Eigen3::Eigen Threads::Threads)
