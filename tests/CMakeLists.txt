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
add_subdirectory(peer)
