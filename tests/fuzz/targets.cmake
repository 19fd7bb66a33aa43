# The fuzz targets: ONE line each. Read by tests/fuzz/CMakeLists.txt (the clang subproject, which
# builds the executables) and by tests/CMakeLists.txt (which registers `ctest -L fuzz` runs of
# them). Arguments: the target name (source tests/fuzz/fuzz_<name>.cpp, corpus
# tests/fuzz/corpus/<name>/), RUNS (libFuzzer -runs, bounded by count, never by time), SOURCES
# (library .cpp files under src/ the target needs) and optional LIBS (hdf5).
# To add the calibration dataset reader later:
#   dem_fuzz_target(calib_dataset RUNS 20000 SOURCES src/calib/dataset.cpp src/config/config.cpp src/config/schema.cpp src/config/key_hints.cpp)
dem_fuzz_target(config_toml RUNS 4000 SOURCES src/config/config.cpp src/config/schema.cpp src/config/key_hints.cpp)
dem_fuzz_target(config_set RUNS 4000 SOURCES src/config/config.cpp src/config/schema.cpp src/config/key_hints.cpp)
dem_fuzz_target(timeseries_bytes RUNS 50000 SOURCES src/io/timeseries.cpp src/io/h5.cpp src/io/storage.cpp LIBS hdf5)
