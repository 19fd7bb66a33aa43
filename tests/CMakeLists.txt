find_package(GTest REQUIRED)
set(DEM_MPIEXEC ${MPIEXEC_EXECUTABLE} --oversubscribe)

# unit/ and verification/: serial code under test (no MPI inside), one binary each.
file(GLOB DEM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/verification/*.cpp)
add_library(dem_test_util STATIC test_util.cpp)
target_link_libraries(dem_test_util PUBLIC dem_core GTest::gtest)
add_executable(dem_unit_tests ${DEM_UNIT_TESTS} test_main.cpp)
target_link_libraries(dem_unit_tests PRIVATE dem_test_util)
# the closed loop's internal parts (src/calib/loop_*.hpp) are unit-tested too
target_include_directories(dem_unit_tests PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_compile_definitions(dem_unit_tests PRIVATE DEM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(dem_unit_tests PROPERTIES LABELS "unit" DISCOVERY_TIMEOUT 60)

# mpi/: the same binary at np = 1, 2, 3, 4 (4 oversubscribed on 2 cores).
file(GLOB DEM_MPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*.cpp)
if(DEM_MPI_TESTS)
  add_executable(dem_mpi_tests ${DEM_MPI_TESTS} test_main.cpp)
  target_link_libraries(dem_mpi_tests PRIVATE dem_test_util)
  target_compile_definitions(dem_mpi_tests PRIVATE DEM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  foreach(np 1 2 3 4)
    add_test(NAME mpi_np${np} COMMAND ${DEM_MPIEXEC} -n ${np} $<TARGET_FILE:dem_mpi_tests>)
    set_tests_properties(mpi_np${np} PROPERTIES LABELS "mpi" PROCESSORS ${np}
      ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  endforeach()
endif()

# Layout rule: only parallel/ includes <mpi.h> (ARCHITECTURE principle 4).
add_test(NAME layout_mpi_only_in_parallel
  COMMAND sh -c "! grep -rl '<mpi.h>' include src | grep -v '/parallel/'"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(layout_mpi_only_in_parallel PROPERTIES LABELS "layout")

# The documented defaults file is exactly what the schema prints.
add_test(NAME config_defaults_file_matches_schema
  COMMAND sh -c "$<TARGET_FILE:dem_triaxial> --print-config > defaults.generated.toml && diff -u ${CMAKE_SOURCE_DIR}/drivers/configs/defaults.toml defaults.generated.toml")
set_tests_properties(config_defaults_file_matches_schema PROPERTIES LABELS "unit"
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# The config reference (docs/config_reference.md) is exactly what tools/config_reference.py makes
# of both tools' --print-config; every relative link of README.md, CHANGELOG.md and docs/ resolves.
add_test(NAME docs_config_reference_matches
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/config_reference.py --triaxial $<TARGET_FILE:dem_triaxial>
    --calibrate $<TARGET_FILE:dem_calibrate> --check ${CMAKE_SOURCE_DIR}/docs/config_reference.md)
set_tests_properties(docs_config_reference_matches PROPERTIES LABELS "unit;docs"
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
add_test(NAME docs_links COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_links.py ${CMAKE_SOURCE_DIR})
set_tests_properties(docs_links PROPERTIES LABELS "unit;docs")

# regression/: issue 4, the true triaxial test end to end through the driver (labels
# "regression" and "badinput"). One uninterrupted reduced run (fixture tt_ref, np 2) is shared by
# the checks of the isotropic end state, the servo during shearing and the Love-Weber stress. From
# its last isotropic checkpoint a run halts in the middle of the shear (tt_halt_shear, exit 3);
# the restarts from there at np 2, 1 and 3 must reproduce tt_ref bit for bit; the b = 0 and b = 1
# runs continue the same isotropic checkpoint. See tests/regression/triaxial_regression.py.
set(DEM_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's python3 with h5py, numpy, matplotlib (tools/*.py)")
set(DEM_REG_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
set(DEM_REG ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/triaxial_regression.py
  --exe $<TARGET_FILE:dem_triaxial> --mpiexec ${MPIEXEC_EXECUTABLE}
  --config ${CMAKE_CURRENT_SOURCE_DIR}/regression/triaxial_small.toml
  --out ${CMAKE_CURRENT_BINARY_DIR}/regression_out)
function(dem_regression name)
  cmake_parse_arguments(R "" "PROCESSORS;SETUP" "REQUIRES;ARGS" ${ARGN})
  add_test(NAME ${name} COMMAND ${DEM_REG} ${R_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS "regression" ENVIRONMENT "${DEM_REG_ENV}"
    PROCESSORS ${R_PROCESSORS})
  if(R_SETUP)
    set_tests_properties(${name} PROPERTIES FIXTURES_SETUP ${R_SETUP})
  endif()
  if(R_REQUIRES)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED "${R_REQUIRES}")
  endif()
endfunction()
dem_regression(triaxial_ref_run            PROCESSORS 2 SETUP tt_ref ARGS ref)
dem_regression(triaxial_isotropic_end      PROCESSORS 1 REQUIRES tt_ref ARGS check-isotropic)
dem_regression(triaxial_shear_servo_b0.5   PROCESSORS 1 REQUIRES tt_ref ARGS check-shear --b 0.5)
dem_regression(triaxial_love_weber_vs_wall PROCESSORS 1 REQUIRES tt_ref ARGS check-lw)
dem_regression(triaxial_halt_shear         PROCESSORS 2 SETUP tt_halt_shear REQUIRES tt_ref ARGS halt-shear)
dem_regression(triaxial_restart_same_np    PROCESSORS 2 REQUIRES "tt_ref;tt_halt_shear" ARGS restart --np 2)
dem_regression(triaxial_restart_np1        PROCESSORS 1 REQUIRES "tt_ref;tt_halt_shear" ARGS restart --np 1)
dem_regression(triaxial_restart_np3        PROCESSORS 2 REQUIRES "tt_ref;tt_halt_shear" ARGS restart --np 3)
dem_regression(triaxial_shear_servo_b0     PROCESSORS 2 REQUIRES tt_ref ARGS shear-b --b 0)
dem_regression(triaxial_shear_servo_b1     PROCESSORS 2 REQUIRES tt_ref ARGS shear-b --b 1)

# Table 1's particle counts at full size (generation only) and the full-size placement.
file(GLOB DEM_REGRESSION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regression/*.cpp)
add_executable(dem_regression_tests ${DEM_REGRESSION_TESTS} test_main.cpp)
target_link_libraries(dem_regression_tests PRIVATE dem_test_util)
gtest_discover_tests(dem_regression_tests PROPERTIES LABELS "regression" DISCOVERY_TIMEOUT 60
  ENVIRONMENT "${DEM_REG_ENV}")

# Bad input of the driver: message naming the key/file and the valid range, exit code 2, the
# output folder untouched. The table of cases is docs/bad_input.md (written by --markdown).
add_test(NAME triaxial_bad_input
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/bad_input.py --exe $<TARGET_FILE:dem_triaxial>
    --mpiexec ${MPIEXEC_EXECUTABLE} --work ${CMAKE_CURRENT_BINARY_DIR}/badinput_out)
set_tests_properties(triaxial_bad_input PROPERTIES LABELS "badinput" ENVIRONMENT "${DEM_REG_ENV}" PROCESSORS 2)

# regression/: tools/figures.py on a real tiny sweep (3 tests, b = 0, 0.5 on 2 ranks, 1); checks the
# data behind every figure against the time series (issue 5).
add_test(NAME regression_figures
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/figures_regression.py
          --dem $<TARGET_FILE:dem_triaxial> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/regression/figures_tiny.toml
          --figures ${CMAKE_SOURCE_DIR}/tools/figures.py
          --work ${CMAKE_CURRENT_BINARY_DIR}/regression_figures)
set_tests_properties(regression_figures PROPERTIES LABELS "regression" PROCESSORS 2
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
# regression/: tools/scorecard_compare.py (the size table of the full-size campaign) on the committed scorecard
add_test(NAME regression_scorecard_compare
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/scorecard_compare.py
          --repo ${CMAKE_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/regression_scorecard_compare)
set_tests_properties(regression_scorecard_compare PROPERTIES LABELS "regression")
# the scorecard's seed scatter and its 'not resolved' comparisons (tools/demtools/scorecard_stats.py)
add_test(NAME scorecard_stats
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/scorecard_stats.py --repo ${CMAKE_SOURCE_DIR})
set_tests_properties(scorecard_stats PROPERTIES LABELS "unit")
# python/: the package tools/demtools (readers of results.h5, timeseries.csv, runs.csv, sweep files;
# figures_data; report) on small files the tests write, and the tools/ scripts that import it
add_test(NAME python_demtools
  COMMAND ${DEM_PYTHON} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/python -p "test_*.py" -v)
set_tests_properties(python_demtools PROPERTIES LABELS "unit;python")
add_subdirectory(peer)

# viewer/: ParaView reads and draws a snapshot of a tiny run (issue 27 item 5, docs/viewing.md):
# tools/paraview_render.py under pvpython and xvfb-run; skipped (77) where they are missing
# (tools/install_deps.sh --paraview installs them; tools/run_tests.sh does).
add_test(NAME viewer_paraview
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.py
          --exe $<TARGET_FILE:dem_triaxial> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_tiny.toml
          --render ${CMAKE_SOURCE_DIR}/tools/paraview_render.py
          --work ${CMAKE_CURRENT_BINARY_DIR}/viewer_out)
set_tests_properties(viewer_paraview PROPERTIES LABELS "viewer" PROCESSORS 2 SKIP_RETURN_CODE 77
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# fuzz/: libFuzzer targets (issue 9 item 4), built with clang as a separate project
# (tests/fuzz/CMakeLists.txt) by the fixture fuzz_build, each run for a bounded number of inputs
# (-runs, never wall time) on its committed seed corpus; new inputs go to the build folder only.
# One line per target in tests/fuzz/targets.cmake (docs/reliability.md).
find_program(DEM_CLANGXX NAMES clang++ clang++-14)
if(DEM_CLANGXX)
  set(DEM_FUZZ_BIN ${CMAKE_BINARY_DIR}/fuzz)
  add_test(NAME fuzz_build
    COMMAND sh -c "${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/fuzz -B ${DEM_FUZZ_BIN} -DCMAKE_CXX_COMPILER=${DEM_CLANGXX} -DCMAKE_C_COMPILER=clang > /dev/null && ${CMAKE_COMMAND} --build ${DEM_FUZZ_BIN} -j 2")
  set_tests_properties(fuzz_build PROPERTIES LABELS "fuzz" FIXTURES_SETUP dem_fuzz PROCESSORS 2)
  function(dem_fuzz_target name)
    cmake_parse_arguments(F "" "RUNS" "SOURCES;LIBS" ${ARGN})
    add_test(NAME fuzz_${name}
      COMMAND sh -c "rm -rf work_${name} && mkdir -p work_${name} && ${DEM_FUZZ_BIN}/fuzz_${name} -runs=${F_RUNS} -seed=1 -max_len=2048 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 work_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name}"
      WORKING_DIRECTORY ${DEM_FUZZ_BIN})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS "fuzz" FIXTURES_REQUIRED dem_fuzz)
  endfunction()
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/targets.cmake)
else()
  message(STATUS "clang++ not found: the fuzz tests (ctest -L fuzz) are not registered (tools/install_deps.sh installs clang)")
endif()

# issue 9: numerical fault detectors (each fault injected, np 1 and 2) and crash safety (kill -9
# of one rank of a 2-rank run, restart, bit-identical to the uninterrupted run). docs/reliability.md.
add_test(NAME triaxial_faults
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/faults.py --exe $<TARGET_FILE:dem_triaxial>
    --mpiexec ${MPIEXEC_EXECUTABLE} --shear-config ${CMAKE_CURRENT_SOURCE_DIR}/regression/crash_tiny.toml
    --work ${CMAKE_CURRENT_BINARY_DIR}/faults_out)
set_tests_properties(triaxial_faults PROPERTIES LABELS "faults" ENVIRONMENT "${DEM_REG_ENV}" PROCESSORS 2)
add_test(NAME triaxial_crash_restart
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/crash_restart.py --exe $<TARGET_FILE:dem_triaxial>
    --mpiexec ${MPIEXEC_EXECUTABLE} --config ${CMAKE_CURRENT_SOURCE_DIR}/regression/crash_tiny.toml
    --work ${CMAKE_CURRENT_BINARY_DIR}/crash_out)
set_tests_properties(triaxial_crash_restart PROPERTIES LABELS "crash" ENVIRONMENT "${DEM_REG_ENV}" PROCESSORS 2)
# calibration/: the closed loop with measured data (issue 7). Bad dataset folders given to
# dem_calibrate (exit 2, message naming file and row, output folder not created), and the tiny
# undeclared-effect check: a synthetic dataset made with one effect on, the loop not told, must
# name that effect and at least halve the error (tests/calibration/undeclared_effect.py).
add_test(NAME calib_bad_input
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/calib_bad_input.py
          --exe $<TARGET_FILE:dem_calibrate> --work ${CMAKE_CURRENT_BINARY_DIR}/calib_bad_input)
set_tests_properties(calib_bad_input PROPERTIES LABELS "badinput;calibration" ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_study_options
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/study_options.py)
set_tests_properties(calib_study_options PROPERTIES LABELS "unit")
add_test(NAME calib_synth_protocol
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/synth_protocol.py
          --exe $<TARGET_FILE:dem_calibrate> --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_synth_protocol)
# Fails unless the generator writes the rate / H/D columns and an ISO test, the folder reads back,
# and the simulations behind it ran at the mapped rate (inertial number) and slenderness (particles).
set_tests_properties(calib_synth_protocol PROPERTIES LABELS "calibration" ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_interrupt
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/calib_interrupt.py
          --exe $<TARGET_FILE:dem_calibrate> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_interrupt)
# Fails unless a signal stops the loop with exit 3, only complete simulations are cached, and the
# same command then finishes with the answer of an uninterrupted run.
set_tests_properties(calib_interrupt PROPERTIES LABELS "calibration" PROCESSORS 2 ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_remap_effects
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/remap_effects.py
          --exe $<TARGET_FILE:dem_calibrate> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_remap_effects)
# Fails unless, with mapping.remap, a confirmed candidate (hertz) gets density tables measured with
# it on and its own preparations, and mapping.remap_effects = false keeps the base model's.
set_tests_properties(calib_remap_effects PROPERTIES LABELS "calibration" PROCESSORS 2 ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_identify
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/identify.py
          --exe $<TARGET_FILE:dem_calibrate> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_identify)
# Fails unless dem_calibrate --identify separates the effect's signal, what a base refit cannot absorb
# and the seed floor on synthesized cohesion data as its report says, and rejects bad truth files.
set_tests_properties(calib_identify PROPERTIES LABELS "calibration" PROCESSORS 2 ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_state_effect
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/state_effect.py
          --exe $<TARGET_FILE:dem_calibrate> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_state_effect)
# Fails unless the loop names the state effect (assembly) in data made with it, its final model
# prepares with tables of its own (a wider void-ratio range, every test near its lab Dr), and
# --predict replays that model from the cache.
set_tests_properties(calib_state_effect PROPERTIES LABELS "calibration" PROCESSORS 2 ENVIRONMENT "${DEM_REG_ENV}")
add_test(NAME calib_undeclared_cohesion
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_effect.py
          --exe $<TARGET_FILE:dem_calibrate> --mpiexec ${MPIEXEC_EXECUTABLE} --np 2
          --config ${CMAKE_CURRENT_SOURCE_DIR}/calibration/undeclared_tiny.toml
          --effect cohesion --param cohesion.f --value 1.0
          --work ${CMAKE_CURRENT_BINARY_DIR}/calib_undeclared_cohesion)
# Fails if the loop names another effect (or none), if the recalibrated error is not at most half
# the base model's, or if the held-out error grows (docs/calibration.md, "Undeclared effect").
set_tests_properties(calib_undeclared_cohesion PROPERTIES LABELS "calibration" PROCESSORS 2
  ENVIRONMENT "${DEM_REG_ENV}")
# sweep/: parameter sweeps as batch jobs (issue 6): expansion, the job scripts' skip/resume and
# signal -> checkpoint -> restart logic (compared bit for bit with an uninterrupted run), and a
# two-task array job on a real single-node SLURM (label "slurm"; installs slurm-wlm and munge with
# apt-get when missing; skipped, return code 77, only when that is impossible).
set(DEM_SWEEP_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
add_test(NAME sweep_expand
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_expand.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_expand)
set_tests_properties(sweep_expand PROPERTIES LABELS "sweep" ENVIRONMENT "${DEM_SWEEP_ENV}")
add_test(NAME sweep_restart
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_restart.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_restart)
set_tests_properties(sweep_restart PROPERTIES LABELS "sweep" PROCESSORS 2 ENVIRONMENT "${DEM_SWEEP_ENV}")
# Prepare once, shear many (issue 24): shared preparations against per-test runs bit for bit at 1 and
# 2 ranks, the lock between two runners, a failed or missing preparation; the shear-only keys, the
# stop-after/restart chain, a failing status query and the scripts' --help/--version (issue 27).
add_test(NAME sweep_prepare
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_prepare.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_prepare)
set_tests_properties(sweep_prepare PROPERTIES LABELS "sweep" PROCESSORS 2 ENVIRONMENT "${DEM_SWEEP_ENV}")
add_test(NAME sweep_prepare_keys
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_prepare_keys.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --mpiexec ${MPIEXEC_EXECUTABLE} --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_prepare_keys)
set_tests_properties(sweep_prepare_keys PROPERTIES LABELS "sweep" PROCESSORS 2 ENVIRONMENT "${DEM_SWEEP_ENV}")
add_test(NAME sweep_slurm_array
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_slurm.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_slurm)
set_tests_properties(sweep_slurm_array PROPERTIES LABELS "slurm;sweep" PROCESSORS 2 SKIP_RETURN_CODE 77
  TIMEOUT 1800 RESOURCE_LOCK slurm_cluster ENVIRONMENT "${DEM_SWEEP_ENV}")  # TIMEOUT: a safety net for hung daemons only
# Chaos test of the batch layer (issue 28): 8 tiny tests (2 shared preparations) run by the local
# runner, and by a real single-node SLURM, while a seeded driver kills ranks, mpirun and task
# scripts, signals runners, requeues tasks, starts a second runner, damages checkpoints, fills a
# test's disk (its own tmpfs) and makes the status query fail; every result must equal an
# uninterrupted run bit for bit, no finished result may be written again, every fault must show in
# runs.csv or a log (tests/sweep/test_chaos.py). The SLURM one is skipped (77) only when slurm-wlm
# and munge cannot be installed.
add_test(NAME sweep_bad_input
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_bad_input.py --repo ${CMAKE_SOURCE_DIR}
          --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_bad_input)
# Fails unless a runner on a folder that is not a sweep, a sweep with two tests of one name and an
# --only/--redo naming no test each end with one message, nothing started and nothing written.
set_tests_properties(sweep_bad_input PROPERTIES LABELS "badinput;sweep")
add_test(NAME sweep_chaos_local
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_chaos.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --mode local --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_chaos_local)
set_tests_properties(sweep_chaos_local PROPERTIES LABELS "chaos" PROCESSORS 2 TIMEOUT 1800
  ENVIRONMENT "${DEM_SWEEP_ENV}")
add_test(NAME sweep_chaos_slurm
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_chaos.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --mode slurm --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_chaos_slurm)
set_tests_properties(sweep_chaos_slurm PROPERTIES LABELS "chaos;slurm" PROCESSORS 2 SKIP_RETURN_CODE 77 TIMEOUT 1800
  RESOURCE_LOCK slurm_cluster ENVIRONMENT "${DEM_SWEEP_ENV}")

# issue 27: units on every output column (results.h5 attributes, timeseries.csv name suffixes, the
# table of docs/outputs.md, checked on a tiny real run), the command line of tools/calib_report.py,
# and --version of the drivers (the code version, as results.h5's code_version).
add_test(NAME output_units
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/output_units.py --exe $<TARGET_FILE:dem_triaxial>
    --mpiexec ${MPIEXEC_EXECUTABLE} --docs ${CMAKE_SOURCE_DIR}/docs/outputs.md
    --work ${CMAKE_CURRENT_BINARY_DIR}/output_units)
set_tests_properties(output_units PROPERTIES LABELS "regression" ENVIRONMENT "${DEM_REG_ENV}" PROCESSORS 2)
add_test(NAME calib_report_cli
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/calibration/calib_report_cli.py
    --script ${CMAKE_SOURCE_DIR}/tools/calib_report.py --version-prefix "calib_report.py ${PROJECT_VERSION} ("
    --report ${CMAKE_SOURCE_DIR}/results/calibration/kfs --work ${CMAKE_CURRENT_BINARY_DIR}/calib_report_cli)
set_tests_properties(calib_report_cli PROPERTIES LABELS "calibration")
foreach(drv dem_calibrate dem_bench dem_crosscheck)
  add_test(NAME ${drv}_version COMMAND $<TARGET_FILE:${drv}> --version)
  set_tests_properties(${drv}_version PROPERTIES LABELS "unit" ENVIRONMENT "${DEM_REG_ENV}"
    PASS_REGULAR_EXPRESSION "^${drv} ${PROJECT_VERSION} \\([^)]+\\)\n$")
endforeach()
