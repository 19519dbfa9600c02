# wingbenchd: the event loop, the acquisition thread, the control socket.
# Thin: its logic is in lib/. libsystemd gives it sd-event, sd-daemon
# (notify, watchdog, socket activation) and sd-journal.
systemd_dep = dependency('libsystemd')

wingbenchd_exe = executable('wingbenchd',
  'wingbenchd.c',
  'acquire.c',
  'control.c',
  'run.c',
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [lib_dep, systemd_dep, threads_dep],
  install : true)

# The man page, with the paths this build was configured with.
wingbenchd_man = configure_file(
  input : 'wingbenchd.8.in', output : 'wingbenchd.8',
  configuration : {
    'RIG_PATH' : sysconf_dir / 'rig.ini',
    'STATE_DIR' : state_dir,
    'SOCKET_PATH' : socket_path,
  })
install_man(wingbenchd_man)
