cmake_minimum_required(VERSION 3.22)
project(sextant VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3")
# The instruction-set levels built (src/sextant/dispatch/isa_level.hpp): the whole program
# once per level, each its own program (sextant-LEVEL) and Python module, and the `sextant`
# launcher (and the Python package) starting the highest the CPU runs. The tracker's SIMD
# lanes follow the level: 2 doubles with x86-64 (SSE2), 4 with x86-64-v3 (AVX2), 8 with
# x86-64-v4 (AVX-512). The default is portable: every x86-64 CPU runs the package, each at
# its widest lanes. "host": only the highest level the build machine runs (one compile:
# scripts/build.sh, the test build); "native": -march=native, for this machine alone.
set(SEXTANT_LEVELS "x86-64;x86-64-v3;x86-64-v4" CACHE STRING
    "x86-64 levels to build (x86-64, x86-64-v2, x86-64-v3, x86-64-v4, native), or host")
option(SEXTANT_BUILD_TESTS "Build the tests" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer over everything (scripts/test-sanitizers.sh);
# with clang also the libFuzzer harnesses in fuzz/.
option(SEXTANT_SANITIZE "Build with ASan + UBSan (and, with clang, the libFuzzer harnesses)" OFF)
if(SEXTANT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options(-fsanitize=fuzzer-no-link)
    # One shared sanitizer runtime for the CLI, the tests and the Python module (which the
    # uninstrumented interpreter loads with LD_PRELOAD): a CLI started from the Python
    # tests inherits that LD_PRELOAD, and a static runtime would then be a second one.
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libclang_rt.asan-x86_64.so
                    OUTPUT_VARIABLE SEXTANT_ASAN_RUNTIME OUTPUT_STRIP_TRAILING_WHITESPACE)
    get_filename_component(asan_dir ${SEXTANT_ASAN_RUNTIME} DIRECTORY)
    add_link_options(-shared-libsan -Wl,-rpath,${asan_dir})
  endif()
endif()

find_package(OpenMP)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(NLopt REQUIRED)
option(SEXTANT_MPI "Build with MPI (OpenMPI) for mpirun -np N sextant scan|run" ON)
if(SEXTANT_MPI)
  find_package(MPI COMPONENTS C)
  if(NOT MPI_C_FOUND)
    message(STATUS "MPI not found: building without MPI")
  endif()
endif()

# The git revision, read at every build (cmake/git_revision.cmake), not only at configure.
set(SEXTANT_REVISION_HEADER ${CMAKE_BINARY_DIR}/generated/sextant_git_revision.h)
add_custom_target(sextant_git_revision
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${SEXTANT_REVISION_HEADER} -P
                          ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
                  BYPRODUCTS ${SEXTANT_REVISION_HEADER}
                  COMMENT "git revision")

set(SEXTANT_CORE_SOURCES
  src/sextant/elements/element.cpp
  src/sextant/lattice/ring.cpp
  src/sextant/lattice/ring_file.cpp
  src/sextant/lattice/element_yaml.cpp
  src/sextant/interchange/ring_input.cpp
  src/sextant/interchange/pals.cpp
  src/sextant/interchange/lattice_export.cpp
  src/sextant/tracking/tracker.cpp
  src/sextant/tracking/turn_loop.cpp
  src/sextant/maps/tpsa.cpp
  src/sextant/maps/ring_map.cpp
  src/sextant/maps/generating_function.cpp
  src/sextant/diagnostics/spin_rate_fit.cpp
  src/sextant/diagnostics/turn_record.cpp
  src/sextant/diagnostics/monitor_record.cpp
  src/sextant/run/beam_run.cpp
  src/sextant/run/result_tables.cpp
  src/sextant/optics/optics.cpp
  src/sextant/optics/spin_optics.cpp
  src/sextant/optics/spin_optimize.cpp
  src/sextant/io/scenario.cpp
  src/sextant/setup/build.cpp
  src/sextant/io/output.cpp
  src/sextant/interchange/tfs.cpp
  src/sextant/interchange/openpmd.cpp
  src/sextant/interchange/hdf5_writer.cpp
  src/sextant/control/control_system.cpp
  src/sextant/control/knob_ramp.cpp
  src/sextant/control/polarimeter.cpp
  src/sextant/physics/residual_gas.cpp
  src/sextant/tracking/gas_scattering.cpp
  src/sextant/physics/rf_noise.cpp
  src/sextant/physics/ibs.cpp
  src/sextant/tracking/rf_noise.cpp
  src/sextant/tracking/ibs_kicks.cpp
  src/sextant/app/runner.cpp
  src/sextant/app/map_check.cpp
  src/sextant/app/optimize.cpp
  src/sextant/app/run_outputs.cpp
  src/sextant/app/summary_table.cpp
  src/sextant/app/run_directory.cpp
  src/sextant/app/resources.cpp
  src/sextant/core/yaml_document.cpp
  src/sextant/parallel/comm.cpp
  src/sextant/dispatch/isa_level.cpp
)
# Source properties hold for every level's copy of a file.
# The schema table lists only the KeySpec fields each key needs; the rest keep their defaults.
set_source_files_properties(src/sextant/io/scenario.cpp PROPERTIES COMPILE_OPTIONS -Wno-missing-field-initializers)
# Only output.cpp sees the version and the revision (sextant_version(),
# sextant_git_revision()): a new commit then rebuilds one file, not the whole tree.
set_source_files_properties(src/sextant/io/output.cpp PROPERTIES COMPILE_DEFINITIONS
                            "SEXTANT_VERSION=\"${PROJECT_VERSION}\"")
include(GNUInstallDirs)
install(FILES python/sextant/plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/sextant)

# Python module: pybind11 over the core, built against /usr/bin/python3 (Debian's
# numpy lives there), into build/python/sextant/ next to a copy of the pure-Python package.
option(SEXTANT_PYTHON "Build the Python module (needs pybind11-dev)" ON)
if(SEXTANT_PYTHON)
  if(EXISTS /usr/bin/python3 AND NOT DEFINED PYTHON_EXECUTABLE)
    set(PYTHON_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(pybind11 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    message(STATUS "pybind11 not found: no Python module")
  endif()
endif()
set(SEXTANT_PY_DIR ${CMAKE_BINARY_DIR}/python/sextant)

# "host": the highest level this build machine runs, asked of the same code the launcher uses.
if(SEXTANT_LEVELS STREQUAL "host")
  try_run(host_run host_compiled ${CMAKE_BINARY_DIR}/host_level ${CMAKE_SOURCE_DIR}/cmake/host_level.cpp
          CMAKE_FLAGS "-DINCLUDE_DIRECTORIES=${CMAKE_SOURCE_DIR}/src" CXX_STANDARD 20
          RUN_OUTPUT_VARIABLE host_level)
  if(NOT host_compiled OR NOT host_run EQUAL 0)
    message(FATAL_ERROR "SEXTANT_LEVELS=host: cannot find this machine's x86-64 level")
  endif()
  set(SEXTANT_BUILT_LEVELS ${host_level})
else()
  set(SEXTANT_BUILT_LEVELS ${SEXTANT_LEVELS})
endif()
foreach(level IN LISTS SEXTANT_BUILT_LEVELS)
  if(NOT level MATCHES "^(x86-64|x86-64-v2|x86-64-v3|x86-64-v4|native)$")
    message(FATAL_ERROR "SEXTANT_LEVELS: '${level}' is not a level (x86-64, x86-64-v2, x86-64-v3, x86-64-v4, native, or host)")
  endif()
endforeach()
list(LENGTH SEXTANT_BUILT_LEVELS n_levels)
if(n_levels EQUAL 0)
  message(FATAL_ERROR "SEXTANT_LEVELS is empty")
endif()
message(STATUS "sextant levels: ${SEXTANT_BUILT_LEVELS}")

# One level: its core library, its program sextant-LEVEL and its Python module _sextant_ID.
function(sextant_add_level level)
  string(REPLACE "-" "_" id "${level}")
  set(core sextant_core_${id})
  add_library(${core} STATIC ${SEXTANT_CORE_SOURCES})
  target_include_directories(${core} PUBLIC src)
  target_compile_options(${core} PRIVATE -Wall -Wextra -Wpedantic)
  target_compile_options(${core} PUBLIC -march=${level})
  target_compile_definitions(${core} PRIVATE SEXTANT_BUILD_LEVEL="${level}")
  add_dependencies(${core} sextant_git_revision)
  target_include_directories(${core} PRIVATE ${CMAKE_BINARY_DIR}/generated)
  target_link_libraries(${core} PUBLIC Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json)
  target_include_directories(${core} PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(${core} PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
  target_link_libraries(${core} PRIVATE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES} NLopt::nlopt)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(${core} PUBLIC OpenMP::OpenMP_CXX)
  endif()
  # No fused multiply-adds formed by the compiler: every operation is rounded as written,
  # so a particle tracked alone (double) and in a SIMD lane gives the same bits (the
  # compiler may contract a scalar and a vector expression differently otherwise).
  target_compile_options(${core} PUBLIC -ffp-contract=off)
  # GCC 12 warns falsely on _mm512_undefined_pd() inside the AVX-512 sqrt intrinsic (GCC bug 105593).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${core} PUBLIC -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
  set_target_properties(${core} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(SEXTANT_MPI AND MPI_C_FOUND)
    target_compile_definitions(${core} PRIVATE SEXTANT_HAVE_MPI)
    target_link_libraries(${core} PUBLIC MPI::MPI_C)
  endif()

  set(program sextant-${level})
  add_executable(${program} src/sextant/cli/main.cpp)
  # `sextant plot` runs the plotting script installed beside the binary
  # (PREFIX/share/sextant/plot.py, found from the binary's own path), else the one of this
  # source tree (a binary run from build/).
  target_compile_definitions(${program} PRIVATE SEXTANT_PYTHON_DIR="${CMAKE_SOURCE_DIR}/python")
  target_link_libraries(${program} PRIVATE ${core} CLI11::CLI11)
  target_compile_options(${program} PRIVATE -Wall -Wextra -Wpedantic)
  install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

  if(pybind11_FOUND)
    pybind11_add_module(_sextant_${id} src/sextant/python/module.cpp)
    target_compile_definitions(_sextant_${id} PRIVATE SEXTANT_MODULE_NAME=_sextant_${id})
    target_link_libraries(_sextant_${id} PRIVATE ${core})
    set_target_properties(_sextant_${id} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${SEXTANT_PY_DIR})
  endif()
endfunction()

set(SEXTANT_PACKAGE_TARGETS "")
foreach(level IN LISTS SEXTANT_BUILT_LEVELS)
  sextant_add_level(${level})
  string(REPLACE "-" "_" id "${level}")
  list(APPEND SEXTANT_PACKAGE_TARGETS sextant-${level})
  if(pybind11_FOUND)
    list(APPEND SEXTANT_PACKAGE_TARGETS _sextant_${id})
  endif()
  set(best_id ${id})
endforeach()
# The tests, the fuzzers and the benchmarks link the last level listed (the highest, in
# the default list and for "host").
add_library(sextant_core ALIAS sextant_core_${best_id})

# The launcher: built for the baseline (it must start on every x86-64 CPU), it starts
# sextant-LEVEL from its own folder, passing the arguments, signals and exit status through.
string(REPLACE ";" "," levels_csv "${SEXTANT_BUILT_LEVELS}")
add_executable(sextant src/sextant/cli/launcher.cpp src/sextant/dispatch/isa_level.cpp)
if(SEXTANT_SANITIZE)
  # Built plain: the ctest `levels` runs it on CPUs emulated by qemu-user, where the
  # sanitizers' shadow memory does not fit (the emulator is killed).
  set_property(TARGET sextant PROPERTY COMPILE_OPTIONS "")
  set_property(TARGET sextant PROPERTY LINK_OPTIONS "")
endif()
target_include_directories(sextant PRIVATE src)
target_compile_definitions(sextant PRIVATE SEXTANT_BUILT_LEVELS="${levels_csv}")
target_compile_options(sextant PRIVATE -Wall -Wextra -Wpedantic)
install(TARGETS sextant RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
list(APPEND SEXTANT_PACKAGE_TARGETS sextant)
# The levels built, in SEXTANT_LEVELS' order, for the Python loader (_level.py), setup.py
# and the ctest `levels`.
file(WRITE ${SEXTANT_PY_DIR}/_levels.txt "${levels_csv}\n")

if(pybind11_FOUND)
  # The Python package's copy of the launcher's choice (through ctypes: _level.py).
  add_library(sextant_cpu_level SHARED src/sextant/dispatch/isa_level.cpp)
  target_include_directories(sextant_cpu_level PRIVATE src)
  set_target_properties(sextant_cpu_level PROPERTIES PREFIX "" OUTPUT_NAME _cpu_level
                        LIBRARY_OUTPUT_DIRECTORY ${SEXTANT_PY_DIR})
  file(GLOB SEXTANT_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/python/sextant/*.py)
  set(SEXTANT_PY_COPIES "")
  foreach(src ${SEXTANT_PY_SOURCES})
    get_filename_component(name ${src} NAME)
    add_custom_command(OUTPUT ${SEXTANT_PY_DIR}/${name} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${SEXTANT_PY_DIR}/${name}
                       DEPENDS ${src})
    list(APPEND SEXTANT_PY_COPIES ${SEXTANT_PY_DIR}/${name})
  endforeach()
  add_custom_target(sextant_python ALL DEPENDS ${SEXTANT_PY_COPIES} sextant_cpu_level)
  list(APPEND SEXTANT_PACKAGE_TARGETS sextant_python)
endif()
# What `pip install` (setup.py) builds and copies into the package.
add_custom_target(sextant_package DEPENDS ${SEXTANT_PACKAGE_TARGETS})

if(SEXTANT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer harnesses (clang with SEXTANT_SANITIZE): the scenario loader, the ring-file
# reader, --set parsing, the checkpoint reader and the beam-file reader, each run for a bounded time in ctest
# (label `fuzz`) from the committed seeds in fuzz/corpus/.
if(SEXTANT_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND SEXTANT_BUILD_TESTS)
  set(SEXTANT_FUZZ_SECONDS 45 CACHE STRING "seconds each fuzzer runs in ctest")
  foreach(target scenario ring_file set checkpoint beam_file)
    add_executable(fuzz_${target} fuzz/fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE sextant_core)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    set(work ${CMAKE_BINARY_DIR}/fuzz/${target})
    add_test(NAME fuzz:${target}
             COMMAND bash ${CMAKE_SOURCE_DIR}/fuzz/run.sh $<TARGET_FILE:fuzz_${target}> ${CMAKE_SOURCE_DIR}/fuzz/corpus/${target}
                     ${work} ${SEXTANT_FUZZ_SECONDS} ${SEXTANT_ASAN_RUNTIME})
    set_tests_properties(fuzz:${target} PROPERTIES LABELS fuzz TIMEOUT 600)
  endforeach()
endif()
