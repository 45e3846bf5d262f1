find_package(GTest REQUIRED)
add_executable(sextant_tests
  unit/test_rotation.cpp
  unit/test_lanes.cpp
  unit/test_scenario.cpp
  unit/test_beam.cpp
  unit/test_control.cpp
  unit/test_polarimeter.cpp
  unit/test_numerics.cpp
  unit/test_knobs.cpp
  unit/test_observers.cpp
  unit/test_robustness.cpp
  unit/test_map.cpp
  unit/test_map_domain.cpp
  unit/test_beams.cpp
  unit/test_all_kinds.cpp
  unit/test_interchange.cpp
  unit/test_pals.cpp
  physics/test_hybrid696.cpp
  physics/test_residual_gas.cpp
  physics/test_rf_noise.cpp
  physics/test_ibs.cpp
  physics/test_edges.cpp
  physics/test_convergence.cpp
  physics/test_optics.cpp
  physics/test_control_loop.cpp
  physics/test_several_families.cpp
  physics/test_rf.cpp
  physics/test_examples.cpp
  physics/test_errors.cpp
  physics/test_vertical_rate.cpp
  physics/test_spin_optics.cpp
  physics/test_spin_optimize.cpp
)
target_link_libraries(sextant_tests PRIVATE sextant_core GTest::gtest_main)
target_compile_options(sextant_tests PRIVATE -Wall -Wextra)
target_compile_definitions(sextant_tests PRIVATE SEXTANT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(sextant_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The analytic benchmark suite (docs/benchmarks.md): ctest -L benchmarks.
add_executable(sextant_benchmarks benchmarks/test_analytic_benchmarks.cpp benchmarks/test_spin_tune.cpp)
target_link_libraries(sextant_benchmarks PRIVATE sextant_core GTest::gtest_main)
target_compile_options(sextant_benchmarks PRIVATE -Wall -Wextra)
gtest_discover_tests(sextant_benchmarks DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS benchmarks)

add_test(NAME cli_contract COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.sh $<TARGET_FILE:sextant>
         ${CMAKE_CURRENT_SOURCE_DIR}/cli)
# COST: the longest tests start first, so that with -j2 they run beside the short ones
# instead of after them (a fresh clone has no ctest timing history).
set_tests_properties(cli_contract PROPERTIES TIMEOUT 600 COST 300)
if(SEXTANT_SANITIZE)
  # The default study's first millisecond instead of its 20 ms, the optimiser's at-bound
  # case left to the main build (test_cli.sh says why).
  set_tests_properties(cli_contract PROPERTIES ENVIRONMENT "SEXTANT_CLI_SANITIZED=1")
endif()

# The launcher and the instruction-set levels (docs/developing.md).
add_test(NAME levels COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_levels.sh ${CMAKE_BINARY_DIR})
set_tests_properties(levels PROPERTIES TIMEOUT 300)

# Python tests (pytest from Debian's python3-pytest) against the module in build/python.
if(TARGET sextant_python)
  set(py_select "")
  if(SEXTANT_SANITIZE)
    set(py_select -m "not slow")  # whole-run comparisons: the main build runs them
  endif()
  add_test(NAME python COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${py_select}
                               ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set(py_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SEXTANT_BIN=$<TARGET_FILE:sextant>;MPIEXEC=${MPIEXEC_EXECUTABLE}")
  if(SEXTANT_SANITIZE)
    # The interpreter is not instrumented: the sanitizer runtime comes first, leaks of the
    # interpreter itself are not ours.
    list(APPEND py_env "LD_PRELOAD=${SEXTANT_ASAN_RUNTIME}" "ASAN_OPTIONS=detect_leaks=0")
  endif()
  set_tests_properties(python PROPERTIES TIMEOUT 900 COST 400 ENVIRONMENT "${py_env}")
  # sextant serve's Tango device (python3-tango): PyTango and omniORB are not built with
  # the sanitizers, so the sanitizer build leaves this one out.
  if(NOT SEXTANT_SANITIZE)
    add_test(NAME serve_tango COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                                      ${CMAKE_CURRENT_SOURCE_DIR}/serve)
    set_tests_properties(serve_tango PROPERTIES TIMEOUT 300 ENVIRONMENT "${py_env}")
  endif()
endif()

# The documentation site, built with warnings as errors (scripts/build-docs.sh).
if(TARGET sextant_python)
  add_test(NAME docs COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/build-docs.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(docs PROPERTIES TIMEOUT 300 LABELS docs)
endif()

add_test(NAME faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_faults.sh $<TARGET_FILE:sextant>
         ${CMAKE_CURRENT_SOURCE_DIR}/cli)
if(SEXTANT_SANITIZE)
  # Beside the other tests: its signals wait for what they interrupt (a checkpoint, the
  # directory's lock) or land where the sanitizers' tenfold slowness only widens the
  # margin (set-up, a scan's first points, kill -9 over the build's own run length).
  # Started first with the Python tests (2.5 minutes here) instead of alone at the end.
  set_tests_properties(faults PROPERTIES TIMEOUT 600 COST 350)
else()
  set_tests_properties(faults PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# The installed binary draws its figures without the source tree.
add_test(NAME install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_install.sh ${CMAKE_BINARY_DIR})
if(TARGET sextant_python)
  add_test(NAME pip_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_pip_install.sh ${CMAKE_BINARY_DIR}
           ${CMAKE_SOURCE_DIR})
  set_tests_properties(pip_install PROPERTIES TIMEOUT 600)
endif()
set_tests_properties(install PROPERTIES TIMEOUT 300)

# Map mode against element tracking over 1 s of storage (the bench's proof; ~2 min,
# labelled long) and over its first 0.2 s.
add_test(NAME map_accuracy_1s COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_map_accuracy.sh $<TARGET_FILE:sextant>)
set_tests_properties(map_accuracy_1s PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE LABELS long)
add_test(NAME map_accuracy_0.2s COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_map_accuracy.sh $<TARGET_FILE:sextant> 0.2)
set_tests_properties(map_accuracy_0.2s PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

add_test(NAME checkpoint_resume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_resume.sh $<TARGET_FILE:sextant>)
set_tests_properties(checkpoint_resume PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

if(SEXTANT_MPI AND MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  add_test(NAME mpi_np2 COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_mpi.sh $<TARGET_FILE:sextant>
           ${MPIEXEC_EXECUTABLE} ${CMAKE_SOURCE_DIR}/examples)
  set_tests_properties(mpi_np2 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# Examples are tests: each example's run.sh (the command its README gives), into
# build/examples/NAME, then its check.py, which asserts the numbers its README prints
# (tests/examples/readme_check.py says how close, and why). The 1 s storage example runs
# its first 0.2 s here; its whole second (about 200 s) is example:long-storage:full with
# the label `long` (the test command leaves `long` out; ctest -L long runs them). The full
# fill runs 20 s of its 1000 s here. Each example's
# example.py (the same study from Python) runs too, from a scratch folder.
find_program(JUPYTER_NBCONVERT jupyter-nbconvert)
set(SEXTANT_EXAMPLES fixed-sextupole-scan rate-vs-delta fixed-sextupole-sensitivity pid-single-particle pid-beam
    beam-size rf-frequency-offset vertical-field actuator-and-noise gain-sweep rf-voltage long-storage
    edm-two-beams radial-field quad-misalignment geometric-phase full-fill outside-loop spin-analysis two-families)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/example-py)
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/examples ${CMAKE_BINARY_DIR}/example-py/examples SYMBOLIC)
foreach(ex ${SEXTANT_EXAMPLES})
  set(out ${CMAKE_BINARY_DIR}/examples/${ex})
  set(extra "")
  if(ex STREQUAL "fixed-sextupole-sensitivity")
    set(extra " -0.00164862")  # study 1's zero crossing, as the README uses
  elseif(ex STREQUAL "long-storage")
    set(extra " 0.2")  # the first 0.2 s of storage
  elseif(ex STREQUAL "two-families")
    set(extra " 0.1 element")  # 0.1 s of its 1 s (its README's first table)
  endif()
  if(ex STREQUAL "full-fill")
    # The first 20 s of the 1000 s fill (its README's first table), stopped by SIGTERM
    # after 10 s of wall time and continued by run.sh: check.py then asserts the numbers
    # of an uninterrupted run. The whole fill (45 min here) is run.sh without arguments.
    add_test(NAME example:${ex}
             COMMAND bash ${CMAKE_SOURCE_DIR}/tests/examples/interrupt_and_resume.sh 10
                     ${CMAKE_SOURCE_DIR}/examples/${ex}/run.sh ${out} 20)
  else()
    add_test(NAME example:${ex}
             COMMAND bash -c "rm -rf '${out}' && bash '${CMAKE_SOURCE_DIR}/examples/${ex}/run.sh' '${out}'${extra}")
  endif()
  add_test(NAME example:${ex}:check COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/examples/${ex}/check.py ${out})
  set(labels example)
  # Each example tracks on both cores: run them one at a time.
  set_tests_properties(example:${ex} PROPERTIES FIXTURES_SETUP example_${ex} TIMEOUT 1200 RUN_SERIAL TRUE
                       LABELS "${labels}")
  set_tests_properties(example:${ex}:check PROPERTIES FIXTURES_REQUIRED example_${ex} TIMEOUT 60 LABELS "${labels}")
  # Each study's notebook, executed (jupyter nbconvert) on the example's own output: its
  # figures and the README's numbers, asserted.
  if(JUPYTER_NBCONVERT AND EXISTS ${CMAKE_SOURCE_DIR}/examples/${ex}/${ex}.ipynb)
    add_test(NAME notebook:${ex}
             COMMAND ${JUPYTER_NBCONVERT} --to notebook --execute --ExecutePreprocessor.timeout=600
                     --output-dir ${CMAKE_BINARY_DIR}/notebooks ${CMAKE_SOURCE_DIR}/examples/${ex}/${ex}.ipynb)
    set_tests_properties(notebook:${ex} PROPERTIES FIXTURES_REQUIRED example_${ex} TIMEOUT 300
                         LABELS "${labels};notebook"
                         ENVIRONMENT "SEXTANT_STUDY_OUT=${out};PYDEVD_DISABLE_FILE_VALIDATION=1;MPLBACKEND=Agg")
  endif()
  if(TARGET sextant_python AND EXISTS ${CMAKE_SOURCE_DIR}/examples/${ex}/example.py)
    add_test(NAME example:${ex}:python COMMAND /usr/bin/python3 examples/${ex}/example.py
             WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/example-py)
    set_tests_properties(example:${ex}:python PROPERTIES TIMEOUT 1200 RUN_SERIAL TRUE LABELS "example;python"
                         ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MPLBACKEND=Agg")
  endif()
endforeach()

# The studies' full runs (the README tables ctest's short runs do not reach), labelled
# long: the 1 s storage study's whole second, the two-family study's whole second.
foreach(ex long-storage two-families)
  string(REPLACE "-" "_" fixture "example_${ex}_full")
  set(full ${CMAKE_BINARY_DIR}/examples/${ex}-full)
  add_test(NAME example:${ex}:full
           COMMAND bash -c "rm -rf '${full}' && bash '${CMAKE_SOURCE_DIR}/examples/${ex}/run.sh' '${full}'")
  add_test(NAME example:${ex}:full:check COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/examples/${ex}/check.py ${full})
  set_tests_properties(example:${ex}:full PROPERTIES FIXTURES_SETUP ${fixture} TIMEOUT 1200 RUN_SERIAL TRUE
                       LABELS "example;long")
  set_tests_properties(example:${ex}:full:check PROPERTIES FIXTURES_REQUIRED ${fixture} TIMEOUT 60
                       LABELS "example;long")
endforeach()

# The floors of src/sextant against the layer table of docs/developing.md: no include
# runs back up or sideways; and the check itself fails on such an include.
add_test(NAME reliability_promises COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_reliability.py
         ${CMAKE_SOURCE_DIR}/docs/reliability.md ${CMAKE_CURRENT_SOURCE_DIR} $<TARGET_FILE:sextant_tests>)
add_test(NAME layering COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.py
                               --root ${CMAKE_SOURCE_DIR})
add_test(NAME layering_self_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.py
                                         --self-test)

# A choice-type scenario key compared with a literal that is not one of its names does
# not compile (core/choice.hpp): the typo check, and its control.
add_test(NAME choice_literal_compiles
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${CMAKE_SOURCE_DIR}/src
                 ${CMAKE_CURRENT_SOURCE_DIR}/compile/choice_literal.cpp)
add_test(NAME choice_typo_does_not_compile
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -DSEXTANT_TYPO -I${CMAKE_SOURCE_DIR}/src
                 ${CMAKE_CURRENT_SOURCE_DIR}/compile/choice_literal.cpp)
set_tests_properties(choice_typo_does_not_compile PROPERTIES WILL_FAIL TRUE)

# The README's claim: the studies without a notebook are exactly the ones it names.
add_test(NAME notebooks_present COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples/notebooks_present.sh)
