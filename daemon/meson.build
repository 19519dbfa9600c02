# wingbenchd: the event loop, the acquisition thread, the control socket.
# Thin: its logic is in lib/. libsystemd gives it sd-event, sd-daemon
# (notify, watchdog, socket activation) and sd-journal.
systemd_dep = dependency('libsystemd')

# (the daemon's executable('wingbenchd', ...) goes here, install : true)

# The man page, with the paths this build was configured with.
wingbenchd_man = configure_file(
  input : 'wingbenchd.8.in', output : 'wingbenchd.8',
  configuration : {
    'RIG_PATH' : sysconf_dir / 'rig.ini',
    'STATE_DIR' : state_dir,
    'SOCKET_PATH' : socket_path,
  })
install_man(wingbenchd_man)
