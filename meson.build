project('wingbench', 'c', 'cpp',
  version : '0.1.0',
  license : 'GPL-3.0-or-later',
  meson_version : '>= 1.0.0',
  default_options : [
    'c_std=c11',
    'cpp_std=c++17',
    'warning_level=3',
    'buildtype=debugoptimized',
    'b_ndebug=if-release',
  ])

cc = meson.get_compiler('c')
# C++ only for lib/basic/dtoa.cc, the C side of libdouble-conversion. It
# uses nothing of the C++ runtime, so every program is linked with the C
# compiler (link_language : 'c'): the clang build (CC=clang) would
# otherwise link with g++, which knows neither clang's sanitizer runtimes
# nor -fsanitize=fuzzer. Give every new executable() the same.
cxx = meson.get_compiler('cpp')

add_project_arguments(
  '-D_GNU_SOURCE',
  cc.get_supported_arguments(
    '-Werror=implicit-function-declaration',
    '-Werror=incompatible-pointer-types',
    '-Werror=int-conversion',
    '-Werror=return-type',
    '-Werror=format=2',
    '-Werror=missing-prototypes',
    '-Werror=strict-prototypes',
    '-Werror=shadow',
    '-Werror=vla',
    '-Werror=pointer-arith',
    '-Wdouble-promotion',
    '-Wno-unused-parameter',
    '-fno-strict-aliasing',
  ),
  language : 'c')

# libFuzzer targets (tests/fuzz): coverage for everything they link.
if get_option('fuzz')
  if cc.get_id() != 'clang'
    error('-Dfuzz=true needs clang (CC=clang)')
  endif
  add_project_arguments('-fsanitize=fuzzer-no-link', language : 'c')
  add_project_link_arguments('-fsanitize=fuzzer-no-link', language : 'c')
endif

m_dep = cc.find_library('m')
threads_dep = dependency('threads')
soxr_dep = dependency('soxr')
sqlite_dep = dependency('sqlite3', version : '>= 3.38')
jansson_dep = dependency('jansson')
expat_dep = dependency('expat')
inih_dep = dependency('inih')
double_conversion_dep = dependency('double-conversion')
if not cxx.has_header_symbol('double-conversion/double-to-string.h',
                             'double_conversion::DoubleToStringConverter',
                             dependencies : double_conversion_dep)
  error('double-conversion headers not found (Debian: libdouble-conversion-dev)')
endif
cmocka_dep = dependency('cmocka')

# liquid-dsp 1.5 ships no pkg-config file.
liquid_lib = cc.find_library('liquid')
if not cc.has_header_symbol('liquid/liquid.h', 'iirfilt_rrrf_create_sos',
                            dependencies : liquid_lib)
  error('liquid-dsp headers not found (Debian: libliquid-dev)')
endif
liquid_dep = declare_dependency(dependencies : liquid_lib)

systemd_pc = dependency('systemd', required : false)
if systemd_pc.found()
  systemd_unit_dir = systemd_pc.get_variable(pkgconfig : 'systemdsystemunitdir')
else
  systemd_unit_dir = get_option('prefix') / 'lib/systemd/system'
endif

python3_ref = find_program('/usr/bin/python3', required : false)
scipy_found = false
if python3_ref.found()
  scipy_found = run_command(python3_ref, '-c', 'import scipy.signal',
                            check : false).returncode() == 0
endif

golden_dir = meson.project_source_root() / '..' / 'shared' / 'golden'

# The daemon's folders (lib/paths.h): under systemd, StateDirectory= gives
# /var/lib/wingbench and the socket unit makes /run/wingbench (systemd/).
state_dir = get_option('prefix') / get_option('localstatedir') / 'lib' / 'wingbench'
sysconf_dir = get_option('prefix') / get_option('sysconfdir') / 'wingbench'
runtime_dir = '/run/wingbench'
# lib/paths.c's wb_default_socket_path(), for the socket unit and the man
# page (tests/units-verify.sh checks that they agree).
socket_path = runtime_dir / 'wingbenchd.sock'

conf = configuration_data()
conf.set_quoted('WB_VERSION', meson.project_version())
conf.set_quoted('WB_STATE_DIR', state_dir)
conf.set_quoted('WB_RUNTIME_DIR', runtime_dir)
conf.set_quoted('WB_SYSCONF_DIR', sysconf_dir)
configure_file(output : 'config.h', configuration : conf)
config_inc = include_directories('.')

subdir('filters')
subdir('lib')
subdir('daemon')
subdir('systemd')
subdir('tools')
subdir('tests')

summary({
  'soxr' : soxr_dep.version(),
  'liquid-dsp' : liquid_lib.found(),
  'double-conversion' : double_conversion_dep.found(),
  'sqlite3' : sqlite_dep.version(),
  'jansson' : jansson_dep.version(),
  'expat' : expat_dep.version(),
  'inih' : inih_dep.version(),
  'cmocka' : cmocka_dep.version(),
  'scipy reference' : scipy_found,
  'libFuzzer targets' : get_option('fuzz'),
  'golden data' : golden_dir,
  'systemd units' : get_option('systemd') ? systemd_unit_dir : 'not installed',
  'sysusers.d' : get_option('systemd') ? sysusers_dir : 'not installed',
  'udev rules' : get_option('systemd') ? udev_rules_dir : 'not installed',
  'state folder' : state_dir,
  'rig file' : sysconf_dir / 'rig.ini',
}, section : 'Dependencies')
