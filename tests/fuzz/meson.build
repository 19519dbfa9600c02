# Fuzz targets (tests/fuzz/fuzz-<parser>.c). Each one is always built with
# a small main() that replays its seed corpus, tests/fuzz/corpus-<parser>/,
# as a test of suite 'fuzz'. With -Dfuzz=true (clang), the whole tree is
# built with coverage instrumentation and each target is also a libFuzzer
# program against the library itself (as systemd's llvm-fuzz does), run by
# hand or by tools/fuzz.sh:
#   build-fuzz/tests/fuzz/fuzz-csv-libfuzzer -max_total_time=60 \
#       tests/fuzz/corpus-csv
fuzz_targets = ['csv', 'atical', 'rig', 'trace', 'repfile', 'import', 'rpc']
fuzz_inc = include_directories('..')
valgrind = find_program('valgrind', required : false)

foreach f : fuzz_targets
  name = 'fuzz-' + f
  driver = executable(name, name + '.c', 'replay.c',
    link_language : 'c',
    include_directories : [config_inc, fuzz_inc],
    dependencies : [lib_dep])
  test(name, driver,
    args : [meson.current_source_dir() / 'corpus-' + f],
    suite : 'fuzz', timeout : 120)
  # The control protocol's decoder, what any local user can reach, also
  # under valgrind's memcheck (leaks and uninitialised reads) in the build
  # without sanitizers.
  if f == 'rpc' and valgrind.found() and get_option('b_sanitize') == 'none'
    test(name + '-memcheck', valgrind,
      args : ['--error-exitcode=1', '--leak-check=full', '--errors-for-leak-kinds=definite',
              '--quiet', driver, meson.current_source_dir() / 'corpus-' + f],
      suite : 'memcheck', timeout : 300)
  endif

  if get_option('fuzz')
    libfuzzer = executable(name + '-libfuzzer', name + '.c',
      link_args : ['-fsanitize=fuzzer'],
      link_language : 'c',
      include_directories : [config_inc, fuzz_inc],
      dependencies : [lib_dep])
    # About 30 s of fuzzing a target, under the build's sanitizers (the
    # clang build of .ci/run has ASan and UBSan).
    test(name + '-30s', find_program('run-libfuzzer.sh'),
      args : [libfuzzer, meson.current_source_dir() / 'corpus-' + f, '30'],
      suite : 'fuzz-run', timeout : 90)
  endif
endforeach
