cmake_minimum_required(VERSION 3.25)
project(dem_triaxial VERSION 0.1.0 LANGUAGES C CXX)

# Rolling-resistance linear DEM for true triaxial tests on sand-rubber mixtures.
# Targets: dem_core (library), drivers (thin main()s), tests (GoogleTest + ctest).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
option(DEM_NATIVE "Compile for the host CPU (-march=native)" OFF)
option(DEM_BUILD_TESTS "Build the test suite" ON)
option(DEM_FUZZ "Build libFuzzer targets (needs clang)" OFF)

find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "HDF5 must be the parallel (MPI) build: apt-get install libhdf5-openmpi-dev")
endif()
find_package(toml11 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(NLopt REQUIRED CONFIG)
find_package(nlohmann_json 3 REQUIRED CONFIG)  # calibration reports (Debian nlohmann-json3-dev)
find_package(Boost 1.74 REQUIRED)  # Boost.Math: Student t quantiles of the paired gate (Debian libboost-dev)
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)

# Code version recorded in every output file: one generated source, rewritten at every build only
# when `git describe` changes (cmake/version.cmake), so a commit does not rebuild every file.
set(DEM_VERSION_SOURCE ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_custom_target(dem_version
  COMMAND ${CMAKE_COMMAND} -DSRC_DIR=${CMAKE_SOURCE_DIR} -DOUT=${DEM_VERSION_SOURCE}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${DEM_VERSION_SOURCE}
  COMMENT "code version")

set(DEM_WARNINGS -Wall -Wextra -pedantic -Wno-restrict)  # -Wrestrict: GCC 12 false positives in std::string
set(DEM_OPT_FLAGS "")
if(DEM_NATIVE)
  list(APPEND DEM_OPT_FLAGS -march=native)
endif()

file(GLOB_RECURSE DEM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
add_library(dem_core STATIC ${DEM_CORE_SOURCES} ${DEM_VERSION_SOURCE})
add_dependencies(dem_core dem_version)
target_include_directories(dem_core PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_include_directories(dem_core SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS} ${METIS_INCLUDE_DIR})
target_link_libraries(dem_core PUBLIC MPI::MPI_CXX Eigen3::Eigen ${HDF5_C_LIBRARIES} ${METIS_LIBRARY}
  toml11::toml11 CLI11::CLI11 NLopt::nlopt nlohmann_json::nlohmann_json Boost::headers)
target_compile_definitions(dem_core PUBLIC ${HDF5_C_DEFINITIONS} EIGEN_DONT_PARALLELIZE
  DEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_compile_options(dem_core PRIVATE ${DEM_WARNINGS} ${DEM_OPT_FLAGS})
# Bit-identical results across rank counts need strict IEEE arithmetic: no FMA contraction
# (x86-64 GCC would fuse a*b+c differently depending on inlining), no fast-math.
target_compile_options(dem_core PUBLIC -ffp-contract=off -fno-fast-math)

add_subdirectory(drivers)
if(DEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The contact kernel is scalar arithmetic; GCC's SLP vectoriser packs it into SSE2 pairs with many
# shuffles, which measured slower (callgrind instruction counts, benchmarks) than plain scalar code.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/contact/contact_kernel.cpp PROPERTIES COMPILE_OPTIONS "-fno-tree-slp-vectorize")
