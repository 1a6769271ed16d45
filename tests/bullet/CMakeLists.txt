# Tests of the Bullet door and valve worlds (include/amppi/bullet) and of their costs
# (include/amppi/costs/interaction.hpp).
if(NOT TARGET amppi::bullet)
  amppi_missing_test_dependency(TESTS "the tests of amppi::bullet"
                                NEEDS "Bullet 3.24, double precision (libbullet-dev)")
  return()
endif()
foreach(name conformance door valve tunnelling params interaction_cost solver allocation task)
  amppi_add_test(NAME bullet_${name}_test SOURCES ${name}_test.cpp LIBS amppi::bullet
                 TIMEOUT 120 LABELS bullet)
endforeach()
