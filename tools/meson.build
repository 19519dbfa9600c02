wingbench_exe = executable('wingbench',
  'wingbench.c',
  'cmd-filter.c',
  include_directories : config_inc,
  dependencies : [lib_dep],
  install : true)
