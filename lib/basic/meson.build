# The dependency-free basics every module of lib/ (and a fuzzer) can use
# without linking any reader: the error type, the number grammar, the
# whole-file reader, the atomic writer, SHA-256, CRC-32.
basic_src = files(
  'atomicfile.c',
  'crashpoint.c',
  'crc32.c',
  'dtoa.cc',
  'error.c',
  'number.c',
  'readfile.c',
  'sha256.c',
)

libwbbasic = static_library('wbbasic', basic_src,
  include_directories : config_inc,
  dependencies : [threads_dep, m_dep, double_conversion_dep],
  cpp_args : ['-fno-exceptions', '-fno-rtti'],
  gnu_symbol_visibility : 'hidden')

basic_dep = declare_dependency(
  link_with : libwbbasic,
  include_directories : include_directories('.'),
  dependencies : [threads_dep, m_dep, double_conversion_dep])
