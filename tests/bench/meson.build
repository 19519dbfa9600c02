# Benchmarks: programs that print figures, run by hand (see README).
bench_args = ['-DWB_BENCH_DIR="@0@"'.format(meson.current_source_dir())]

executable('bench-filtfilt', 'bench-filtfilt.c',
  c_args : bench_args,
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep])

executable('bench-compare', 'bench-compare.c',
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep])

executable('bench-simrig', 'bench-simrig.c',
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep])

executable('bench-source', 'bench-source.c',
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep])
