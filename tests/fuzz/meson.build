# Fuzz targets (tests/fuzz/fuzz-<parser>.c). Each one is always built with
# a small main() that replays its seed corpus, tests/fuzz/corpus-<parser>/,
# as a test of suite 'fuzz'; with clang, also as a real libFuzzer program
# (not a test), run by hand:
#   build/tests/fuzz/fuzz-csv-libfuzzer -max_total_time=60 \
#       tests/fuzz/corpus-csv
fuzz_targets = [
  # [name, sources of the code under test, built again for libFuzzer so
  #  that coverage reaches them]
  ['csv', files('../../lib/csv.c')],
  ['atical', files('../../lib/atical.c', '../../lib/csv.c')],
  ['rig', files('../../lib/rig.c', '../../lib/csv.c')],
  ['trace', files('../../lib/trace.c', '../../lib/sha256.c')],
]

fuzz_libfuzzer = cc.get_id() == 'clang' and cc.links('''
    #include <stddef.h>
    #include <stdint.h>
    int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);
    int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { return (int)(n && d[0]); }
    ''', args : ['-fsanitize=fuzzer'], name : 'libFuzzer')

foreach f : fuzz_targets
  name = 'fuzz-' + f[0]
  driver = executable(name, name + '.c', 'replay.c',
    include_directories : config_inc,
    dependencies : [lib_dep])
  test(name, driver,
    args : [meson.current_source_dir() / 'corpus-' + f[0]],
    suite : 'fuzz', timeout : 120)

  if fuzz_libfuzzer
    executable(name + '-libfuzzer', name + '.c', f[1],
      c_args : ['-fsanitize=fuzzer,address,undefined'],
      link_args : ['-fsanitize=fuzzer,address,undefined'],
      include_directories : [config_inc, include_directories('../../lib')],
      dependencies : [m_dep, expat_dep, inih_dep],
      build_by_default : true)
  endif
endforeach
