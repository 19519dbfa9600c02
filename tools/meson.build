wingbench_exe = executable('wingbench',
  'wingbench.c',
  'cmd-analyse.c',
  'cmd-calibration.c',
  'cmd-compare.c',
  'cmd-export.c',
  'cmd-filter.c',
  'cmd-import.c',
  'cmd-linkage.c',
  'cmd-plot.c',
  'cmd-replay.c',
  'cmd-runs.c',
  'report.c',
  include_directories : config_inc,
  dependencies : [lib_dep],
  install : true)

install_man('wingbench.1', 'wingbench-rig.5')
