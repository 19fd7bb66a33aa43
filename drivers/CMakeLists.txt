# Thin drivers: each main() parses arguments and calls the library.
foreach(d dem_triaxial dem_bench dem_crosscheck dem_calibrate)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}.cpp)
    add_executable(${d} ${d}.cpp)
    target_link_libraries(${d} PRIVATE dem_core)
    target_compile_options(${d} PRIVATE ${DEM_WARNINGS} ${DEM_OPT_FLAGS})
    set_target_properties(${d} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  endif()
endforeach()
