# The daemon under systemd: its service and socket units, its system user
# (sysusers.d), its folders from boot (tmpfiles.d) and the udev rule that
# gives it the DAQ card. The units are generated so that ExecStart=
# follows the install prefix and the socket is where lib/paths.c looks
# for it.
#
# Folders from systemd.pc and udev.pc, where this system's systemd looks;
# without them, under the prefix (/usr/local/lib/... is searched too).

if systemd_pc.found()
  sysusers_dir = systemd_pc.get_variable(pkgconfig : 'sysusersdir',
    default_value : get_option('prefix') / 'lib' / 'sysusers.d')
  tmpfiles_dir = systemd_pc.get_variable(pkgconfig : 'tmpfilesdir',
    default_value : get_option('prefix') / 'lib' / 'tmpfiles.d')
else
  sysusers_dir = get_option('prefix') / 'lib' / 'sysusers.d'
  tmpfiles_dir = get_option('prefix') / 'lib' / 'tmpfiles.d'
endif
udev_pc = dependency('udev', required : false)
udev_dir = ''
if udev_pc.found()
  udev_dir = udev_pc.get_variable(pkgconfig : 'udevdir', default_value : '')
endif
if udev_dir == ''
  udev_dir = get_option('prefix') / 'lib' / 'udev'
endif
udev_rules_dir = udev_dir / 'rules.d'

# StateDirectory= can only name a folder under /var/lib.
state_directory = 'wingbench'
if get_option('systemd') and state_dir != '/var/lib' / state_directory
  warning('the daemon\'s state folder is @0@, but the unit\'s StateDirectory= gives /var/lib/@1@: configure with -Dlocalstatedir=/var (tools/setup.sh does)'.format(state_dir, state_directory))
endif

unit_conf = configuration_data()
unit_conf.set('bindir', get_option('prefix') / get_option('bindir'))
unit_conf.set('state_directory', state_directory)
unit_conf.set('socket_path', socket_path)

install_units = get_option('systemd')
wingbenchd_service = configure_file(
  input : 'wingbenchd.service.in', output : 'wingbenchd.service',
  configuration : unit_conf,
  install : install_units, install_dir : systemd_unit_dir, install_tag : 'runtime')
wingbenchd_socket = configure_file(
  input : 'wingbenchd.socket.in', output : 'wingbenchd.socket',
  configuration : unit_conf,
  install : install_units, install_dir : systemd_unit_dir, install_tag : 'runtime')
wingbench_sysusers = files('wingbench.sysusers')
wingbench_tmpfiles = files('wingbench.tmpfiles')
wingbench_udev_rule = files('60-wingbench-comedi.rules')
if install_units
  install_data(wingbench_sysusers, install_dir : sysusers_dir, rename : 'wingbench.conf',
    install_tag : 'runtime')
  install_data(wingbench_tmpfiles, install_dir : tmpfiles_dir, rename : 'wingbench.conf',
    install_tag : 'runtime')
  install_data(wingbench_udev_rule, install_dir : udev_rules_dir, install_tag : 'runtime')
endif
