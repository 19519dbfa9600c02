# The domain: files, calibration, rig, analysis, store.
lib_src = files(
  'analysis.c',
  'atical.c',
  'csv.c',
  'repfile.c',
  'linkage.c',
  'readfile.c',
  'rig.c',
  'sha256.c',
  'store.c',
  'trace.c',
)

libwingbench = static_library('wingbench', lib_src,
  include_directories : config_inc,
  dependencies : [filters_dep, expat_dep, inih_dep, jansson_dep, threads_dep, sqlite_dep],
  gnu_symbol_visibility : 'hidden')

lib_dep = declare_dependency(
  link_with : libwingbench,
  include_directories : include_directories('.'),
  dependencies : [filters_dep, expat_dep, inih_dep, jansson_dep, threads_dep, sqlite_dep])
