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

# The whole daemon through its socket: it starts the build tree's
# wingbenchd on the golden run's rig (simulated) and calibration.
executable('bench-daemon', 'bench-daemon.c',
  c_args : ['-DWB_WINGBENCHD="@0@"'.format(wingbenchd_exe.full_path()),
            '-DWB_GOLDEN_RUN="@0@"'.format(golden_dir / 'run-wing8235-20hz')],
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep])
