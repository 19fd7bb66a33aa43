# libFuzzer targets (issue 9 item 4), a separate CMake project because the main build uses GCC and
# libFuzzer needs clang. Built and run by `ctest -L fuzz` of the main build (tests/CMakeLists.txt:
# test fuzz_build configures this folder with clang++ into <build>/fuzz, then fuzz_<name> runs each
# target for a bounded number of inputs on its committed seed corpus). By hand:
#   cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build/fuzz
#   build/fuzz/fuzz_config_toml -runs=20000 tests/fuzz/corpus/config_toml
# Targets are listed in targets.cmake, one line each (docs/reliability.md).
cmake_minimum_required(VERSION 3.25)
project(dem_fuzz LANGUAGES C CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(DEM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
find_package(toml11 REQUIRED CONFIG)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
set(DEM_FUZZ_FLAGS -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)

# Debian's HDF5 is the MPI build: its headers include <mpi.h>
find_package(MPI REQUIRED COMPONENTS C)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)

# Settings of every object of the fuzz build.
function(dem_fuzz_settings t)
  target_include_directories(${t} PRIVATE ${DEM_ROOT}/include)
  target_include_directories(${t} SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(${t} PRIVATE EIGEN_DONT_PARALLELIZE ${HDF5_C_DEFINITIONS})
  target_compile_options(${t} PRIVATE ${DEM_FUZZ_FLAGS})
  target_link_libraries(${t} PRIVATE toml11::toml11 Eigen3::Eigen MPI::MPI_C)
endfunction()

# dem_fuzz_target(<name> RUNS <n> SOURCES <src/...cpp>... [LIBS hdf5])
# Each library source is compiled once (an OBJECT library) however many targets list it.
function(dem_fuzz_target name)
  cmake_parse_arguments(F "" "RUNS" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  dem_fuzz_settings(fuzz_${name})
  foreach(s ${F_SOURCES})
    string(MAKE_C_IDENTIFIER "${s}" id)
    if(NOT TARGET obj_${id})
      add_library(obj_${id} OBJECT ${DEM_ROOT}/${s})
      dem_fuzz_settings(obj_${id})
    endif()
    target_sources(fuzz_${name} PRIVATE $<TARGET_OBJECTS:obj_${id}>)
  endforeach()
  target_link_options(fuzz_${name} PRIVATE ${DEM_FUZZ_FLAGS})
  if("hdf5" IN_LIST F_LIBS)
    target_link_libraries(fuzz_${name} PRIVATE ${HDF5_C_LIBRARIES} MPI::MPI_C)
  endif()
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/targets.cmake)
