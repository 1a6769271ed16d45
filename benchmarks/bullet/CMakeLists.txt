# Speed of the Bullet door and valve worlds and of the solver on them (issue 4's targets).
if(NOT TARGET amppi::bullet)
  return()
endif()
amppi_add_benchmark(NAME bullet_bench SOURCES bullet_bench.cpp LIBS amppi::bullet)
target_include_directories(bullet_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/bullet)
