# Unit tests: one program per module, cmocka.
test_env = environment()
test_env.set('WB_GOLDEN', golden_dir)
test_env.set('WB_BUILD', meson.project_build_root())
test_env.set('WB_SOURCE', meson.project_source_root())
test_env.set('WINGBENCH', wingbench_exe.full_path())

unit_tests = [
  'error',
  'number',
  'atomicfile',
  'json',
  'cheby2',
  'sosfilt',
  'live',
  'spectrum',
  'resample',
  'edges',
  'cycles',
  'stats',
  'csv',
  'atical',
  'rig',
  'linkage',
  'sha256',
  'trace',
  'analysis',
  'repfile',
  'store',
  'pipeline',
  'simrig',
  'lock',
  'linebuf',
  'rpc',
  'ring',
  'source',
  'source-comedi',
]

foreach t : unit_tests
  exe = executable('test-' + t, 'test-' + t + '.c',
    link_language : 'c',
    include_directories : config_inc,
    dependencies : [lib_dep, cmocka_dep])
  test(t, exe, suite : 'unit', env : test_env, timeout : 120)
endforeach

# Golden tests against ../shared/golden (SciPy reference data).
golden_tests = [
  'filters',
]
foreach t : golden_tests
  exe = executable('golden-' + t, 'golden-' + t + '.c',
    link_language : 'c',
    include_directories : config_inc,
    dependencies : [lib_dep, cmocka_dep, jansson_dep])
  test('golden-' + t, exe, suite : 'golden', env : test_env, timeout : 300)
endforeach

# The golden run through the command, with golden/README.md's accuracy
# (standard library Python only).
if python3_ref.found()
  test('golden-run', python3_ref,
    args : [files('golden-run.py')],
    suite : 'golden', env : test_env, depends : wingbench_exe, timeout : 300)
endif

# The trace format's document is enough to read a trace: an independent
# NumPy reader and the document's own recipe, on a seed trace.
if python3_ref.found()
  test('read-trace-seeds', python3_ref,
    args : [files('read_trace.py'), '--check-recipe',
            meson.project_source_root() / 'schemas' / 'trace-format.md',
            meson.current_source_dir() / 'fuzz' / 'corpus-trace' / 'closed-9ch.wbt'],
    suite : 'unit', timeout : 60)
endif

# Command-line tests: the installed command as a technician uses it.
csv2trace = executable('csv2trace', 'csv2trace.c',
  link_language : 'c', include_directories : config_inc, dependencies : [lib_dep])
test_env.set('CSV2TRACE', csv2trace.full_path())
simrun = executable('simrun', 'simrun.c',
  link_language : 'c', include_directories : config_inc, dependencies : [lib_dep])
test_env.set('SIMRUN', simrun.full_path())
cli_tests = [
  'filter',
  'calibration',
  'linkage',
  'analyse',
  'import',
  'store',
  'plot',
  'crash',
  'disk',
  'hostile',
]
foreach t : cli_tests
  test('cli-' + t, find_program('cli-' + t + '.sh'),
    suite : 'cli', env : test_env, depends : [wingbench_exe, csv2trace, simrun], timeout : 300)
endforeach
# The daemon's commands, against a daemon of the test's own.
cli_env = test_env
cli_env.set('WINGBENCHD', wingbenchd_exe.full_path())
test('cli-daemon', find_program('cli-daemon.sh'),
  suite : 'cli', env : cli_env, depends : [wingbench_exe, wingbenchd_exe], timeout : 300)

# The daemon on the simulated rig, issue 10's "done when": each test starts
# its own wingbenchd in a temporary state folder (tests/wbclient.py, the
# standard library only) and speaks JSON-RPC to it; WB_SEED replays the
# cases a failure printed. daemon-access and daemon-user make a user of
# their own, as root only (else skipped, 77); daemon-paths watches the
# daemon with strace when there is one (issue 12).
if python3_ref.found()
  daemon_env = environment({
    'WB_GOLDEN' : golden_dir,
    'WB_BUILD' : meson.project_build_root(),
    'WB_SOURCE' : meson.project_source_root(),
    'WINGBENCH' : wingbench_exe.full_path(),
    'WINGBENCHD' : wingbenchd_exe.full_path(),
  })
  foreach t : ['run', 'sweep', 'stop', 'protocol', 'access', 'crash', 'paths', 'user',
               'hostile', 'diskfull', 'stall', 'dblock', 'killpoints']
    test('daemon-' + t, python3_ref,
      args : [files('daemon-' + t + '.py')],
      suite : 'daemon', env : daemon_env, depends : [wingbenchd_exe, wingbench_exe],
      timeout : 150)
  endforeach
endif

# Cross-checks against SciPy on cases generated across the working range.
cheby2_dump = executable('cheby2-dump', 'cheby2-dump.c',
  link_language : 'c',
  include_directories : config_inc,
  dependencies : [filters_dep])
if scipy_found
  test('scipy-cheby2', python3_ref,
    args : [files('scipy-cheby2.py')],
    suite : 'scipy', env : test_env, depends : [wingbench_exe, cheby2_dump], timeout : 600)
  test('scipy-analysis', python3_ref,
    args : [files('scipy-analysis.py')],
    suite : 'scipy', env : test_env, depends : wingbench_exe, timeout : 900)
  test('scipy-compare', python3_ref,
    args : [files('scipy-compare.py')],
    suite : 'scipy', env : test_env, depends : wingbench_exe, timeout : 900)
endif

# Fuzz targets double as regression tests over their seed corpus.
subdir('fuzz')
subdir('bench')

add_test_setup('valgrind',
  exe_wrapper : ['valgrind', '--error-exitcode=99', '--leak-check=full',
                 '--errors-for-leak-kinds=definite', '--quiet'],
  timeout_multiplier : 20,
  exclude_suites : ['cli', 'scipy', 'daemon'])

# Each public header compiles alone (includes what it needs).
public_headers = [
  'filters/cheby2.h', 'filters/sosfilt.h', 'filters/live.h', 'filters/spectrum.h',
  'filters/resample.h', 'filters/edges.h', 'filters/cycles.h', 'filters/stats.h',
  'lib/basic/atomicfile.h', 'lib/basic/clock.h', 'lib/basic/crc32.h', 'lib/basic/error.h', 'lib/basic/number.h',
  'lib/basic/number-scan.h', 'lib/basic/readfile.h', 'lib/basic/sha256.h',
  'lib/analysis.h', 'lib/atical.h', 'lib/client.h', 'lib/csv.h', 'lib/import.h', 'lib/json.h',
  'lib/linebuf.h', 'lib/linkage.h', 'lib/lock.h', 'lib/params.h', 'lib/paths.h',
  'lib/pipeline.h', 'lib/repfile.h', 'lib/result.h', 'lib/results-json.h', 'lib/rig.h',
  'lib/ring.h', 'lib/rpc.h', 'lib/source.h', 'lib/source-sim.h', 'lib/store.h',
  'lib/storedrun.h', 'lib/trace.h',
]
foreach h : public_headers
  name = h.underscorify()
  src = configure_file(output : 'header-' + name + '.c',
    configuration : {'HEADER' : meson.project_source_root() / h},
    input : 'header.c.in')
  test('header-' + name, executable('header-' + name, src,
      link_language : 'c', include_directories : config_inc, dependencies : [lib_dep],
      c_args : ['-Werror', '-Wno-pedantic']),
    suite : 'unit')
endforeach

# Man pages render without a warning.
groff = find_program('groff', required : false)
if groff.found()
  foreach page : ['tools/wingbench.1', 'tools/wingbench-rig.5']
    test('man-' + page.underscorify(), find_program('sh'),
      args : ['-c', '! groff -man -ww -z "$1" 2>&1 | grep .', 'sh',
              meson.project_source_root() / page],
      suite : 'unit')
  endforeach
endif

# The tree is formatted as .clang-format says.
if find_program('clang-format', required : false).found()
  test('clang-format', find_program('lint-format.sh'), suite : 'lint', env : test_env)
endif

# The Comedi source and wingbenchd against the kernel's comedi_test driver,
# in a QEMU guest (TCG; tests/vm/README.md): a run through the daemon, an
# overrun, the refusals, the drive, oversampling. Needs qemu-system-x86,
# busybox-static and cpio; skips (77) when the kernel package cannot be
# downloaded. wb-vm-check measures in the guest.
wb_vm_check = executable('wb-vm-check', 'vm/wb-vm-check.c',
  link_language : 'c', include_directories : config_inc, dependencies : [lib_dep])
test('comedi-vm', find_program('vm/test-comedi-vm.sh'),
  args : [meson.current_build_dir(), wingbenchd_exe, wingbench_exe, wb_vm_check],
  suite : 'comedi', timeout : 120)

# The daemon's systemd files (systemd/): the units pass systemd-analyze
# verify and agree with lib/paths.c, the sysusers.d entry makes the user,
# systemd-analyze security scores the service 0.5 at most, each exposure
# it still counts explained in the unit; the udev rule through
# udevadm test in a mount namespace. Skipped (77) without the tools.
paths_dump = executable('paths-dump', 'paths-dump.c',
  link_language : 'c', include_directories : config_inc, dependencies : [lib_dep])
test('units-verify', find_program('units-verify.sh'),
  args : [wingbenchd_service, wingbenchd_socket, wingbench_sysusers, wingbench_tmpfiles,
          paths_dump,
          wingbenchd_man, files('../tools/wingbench.1', '../tools/wingbench-rig.5')],
  suite : 'install', env : test_env, timeout : 60)
test('udev-verify', find_program('udev-verify.sh'),
  args : [wingbench_udev_rule],
  suite : 'install', timeout : 60)
if groff.found()
  test('man-wingbenchd.8', find_program('sh'),
    args : ['-c', '! groff -man -ww -z "$1" 2>&1 | grep .', 'sh', wingbenchd_man],
    suite : 'unit')
endif
