# Peer cross-check against LAMMPS (tests/peer/CROSSCHECK.md). Skipped (return code 77) when `lmp`
# is not installed (tools/run_tests.sh installs it: tools/install_deps.sh --lammps).

# Our solver with LAMMPS's lever arm for the spin part of the sliding velocity (R instead of
# R - g/2), the one convention of pair granular that our law does not share: with it the
# trajectories must agree to round-off amplified by the dynamics. Same driver source; the
# kernel object compiled with DEM_PEER_SURFACE_LEVER_ARM takes the place of the library's
# (every symbol of contact_kernel.cpp is defined by it, so the archive member is never linked).
add_executable(dem_crosscheck_surface_lever ${CMAKE_SOURCE_DIR}/drivers/dem_crosscheck.cpp
  ${CMAKE_SOURCE_DIR}/src/contact/contact_kernel.cpp)
target_compile_definitions(dem_crosscheck_surface_lever PRIVATE DEM_PEER_SURFACE_LEVER_ARM)
target_link_libraries(dem_crosscheck_surface_lever PRIVATE dem_core)
target_compile_options(dem_crosscheck_surface_lever PRIVATE ${DEM_WARNINGS} ${DEM_OPT_FLAGS})
set_target_properties(dem_crosscheck_surface_lever PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_test(NAME peer_lammps_crosscheck
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/run_crosscheck.py
    --driver $<TARGET_FILE:dem_crosscheck> --driver-lever $<TARGET_FILE:dem_crosscheck_surface_lever>
    --work ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(peer_lammps_crosscheck PROPERTIES LABELS "peer" SKIP_RETURN_CODE 77
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
