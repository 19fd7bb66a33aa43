find_package(GTest REQUIRED)
set(DEM_MPIEXEC ${MPIEXEC_EXECUTABLE} --oversubscribe)

# unit/ and verification/: serial code under test (no MPI inside), one binary each.
file(GLOB DEM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/verification/*.cpp)
add_library(dem_test_util STATIC test_util.cpp)
target_link_libraries(dem_test_util PUBLIC dem_core GTest::gtest)
add_executable(dem_unit_tests ${DEM_UNIT_TESTS} test_main.cpp)
target_link_libraries(dem_unit_tests PRIVATE dem_test_util)
target_compile_definitions(dem_unit_tests PRIVATE DEM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(dem_unit_tests PROPERTIES LABELS "unit" DISCOVERY_TIMEOUT 60)

# mpi/: the same binary at np = 1, 2, 3.
file(GLOB DEM_MPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*.cpp)
if(DEM_MPI_TESTS)
  add_executable(dem_mpi_tests ${DEM_MPI_TESTS} test_main.cpp)
  target_link_libraries(dem_mpi_tests PRIVATE dem_test_util)
  target_compile_definitions(dem_mpi_tests PRIVATE DEM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  foreach(np 1 2 3)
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

# regression/: tools/figures.py on a real tiny sweep (3 tests, b = 0, 0.5 on 2 ranks, 1); checks the
# data behind every figure against the time series (issue 5).
set(DEM_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's python3 with h5py, numpy, matplotlib (tools/*.py)")
add_test(NAME regression_figures
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/regression/figures_regression.py
          --dem $<TARGET_FILE:dem_triaxial> --mpiexec ${MPIEXEC_EXECUTABLE}
          --config ${CMAKE_CURRENT_SOURCE_DIR}/regression/figures_tiny.toml
          --figures ${CMAKE_SOURCE_DIR}/tools/figures.py
          --work ${CMAKE_CURRENT_BINARY_DIR}/regression_figures)
set_tests_properties(regression_figures PROPERTIES LABELS "regression" PROCESSORS 2
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
add_subdirectory(peer)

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
add_test(NAME sweep_slurm_array
  COMMAND ${DEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_slurm.py --repo ${CMAKE_SOURCE_DIR}
          --dem $<TARGET_FILE:dem_triaxial> --work ${CMAKE_CURRENT_BINARY_DIR}/sweep_slurm)
set_tests_properties(sweep_slurm_array PROPERTIES LABELS "slurm;sweep" PROCESSORS 2 SKIP_RETURN_CODE 77
  TIMEOUT 1800 ENVIRONMENT "${DEM_SWEEP_ENV}")  # TIMEOUT: a safety net for hung daemons only
