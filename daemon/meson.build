# wingbenchd: the event loop, the acquisition thread, the control socket.
# Thin: its logic is in lib/. libsystemd gives it sd-event, sd-daemon
# (notify, watchdog, socket activation) and sd-journal.
systemd_dep = dependency('libsystemd')
