find_package(GTest REQUIRED)
add_executable(sextant_tests
  unit/test_rotation.cpp
  unit/test_lanes.cpp
  unit/test_scenario.cpp
  unit/test_beam.cpp
  unit/test_control.cpp
  unit/test_numerics.cpp
  unit/test_knobs.cpp
  unit/test_observers.cpp
  physics/test_spin_tune.cpp
  physics/test_hybrid696.cpp
  physics/test_edges.cpp
  physics/test_convergence.cpp
  physics/test_optics.cpp
  physics/test_control_loop.cpp
  physics/test_rf.cpp
  physics/test_examples.cpp
)
target_link_libraries(sextant_tests PRIVATE sextant_core GTest::gtest_main)
target_compile_options(sextant_tests PRIVATE -Wall -Wextra)
target_compile_definitions(sextant_tests PRIVATE SEXTANT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(sextant_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

add_test(NAME cli_contract COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:sextant>
         ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set_tests_properties(cli_contract PROPERTIES TIMEOUT 600)

# Python tests (pytest from Debian's python3-pytest) against the module in build/python.
if(TARGET _sextant)
  add_test(NAME python COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python PROPERTIES TIMEOUT 600 ENVIRONMENT
                       "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SEXTANT_BIN=$<TARGET_FILE:sextant>;MPIEXEC=${MPIEXEC_EXECUTABLE}")
endif()

add_test(NAME checkpoint_resume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_resume.sh $<TARGET_FILE:sextant>)
set_tests_properties(checkpoint_resume PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

if(SEXTANT_MPI AND MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  add_test(NAME mpi_np2 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_mpi.sh $<TARGET_FILE:sextant>
           ${MPIEXEC_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples)
  set_tests_properties(mpi_np2 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()
