wingbench_exe = executable('wingbench',
  'wingbench.c',
  'cmd-analyse.c',
  'cmd-calibration.c',
  'cmd-filter.c',
  'cmd-linkage.c',
  include_directories : config_inc,
  dependencies : [lib_dep],
  install : true)

install_man('wingbench.1', 'wingbench-rig.5')
