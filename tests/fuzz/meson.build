# fuzz targets (tests/fuzz/fuzz-*.c)
