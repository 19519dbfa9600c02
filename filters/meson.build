# Pure signal processing: no I/O, no globals; allocation only in constructors.
filters_src = files(
  'cheby2.c',
  'sosfilt.c',
  'live.c',
  'spectrum.c',
  'resample.c',
  'edges.c',
  'cycles.c',
  'stats.c',
)

libwbfilters = static_library('wbfilters', filters_src,
  include_directories : config_inc,
  dependencies : [m_dep, liquid_dep, soxr_dep, threads_dep],
  gnu_symbol_visibility : 'hidden')

filters_dep = declare_dependency(
  link_with : libwbfilters,
  include_directories : include_directories('.'),
  dependencies : [m_dep, liquid_dep, soxr_dep, threads_dep])
