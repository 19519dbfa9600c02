# The domain: files, calibration, rig, analysis, store.
subdir('basic')

lib_src = files(
  'analysis.c',
  'atical.c',
  'client.c',
  'csv.c',
  'import.c',
  'json.c',
  'linebuf.c',
  'linkage.c',
  'lock.c',
  'params.c',
  'paths.c',
  'pipeline.c',
  'repfile.c',
  'results-json.c',
  'ring.c',
  'runfolder.c',
  'rig.c',
  'rpc.c',
  'rpc-messages.c',
  'simrig.c',
  'source.c',
  'source-comedi.c',
  'source-replay.c',
  'source-sim.c',
  'storedrun.c',
  'store.c',
  'store-analyses.c',
  'store-catalog.c',
  'store-compare.c',
  'store-runs.c',
  'store-sql.c',
  'store-staging.c',
  'trace.c',
)

# The migrations, embedded: nothing reads the source tree at run time. Each
# file becomes an array of lines (-Wpedantic warns on string literals over
# 4095 bytes); fs.read() makes meson reconfigure when a .sql file changes.
store_migrations = ['001-initial.sql', '002-run-source.sql']
fs = import('fs')
store_migration_entries = []
foreach f : store_migrations
  store_lines = []
  foreach l : fs.read(meson.project_source_root() / 'schemas' / f).split('\n')
    store_lines += '"' + l.replace('\\', '\\\\').replace('"', '\\"').replace('?', '\\?') + '\\n"'
  endforeach
  store_migration_entries += '{ "@0@", (const char *const[]){ @1@, NULL } }'.format(
    f, ', '.join(store_lines))
endforeach
configure_file(output : 'store-migrations.h',
  configuration : {'WB_STORE_MIGRATIONS' : '{ ' + ', '.join(store_migration_entries) + ' }'})

# The Comedi acquisition source (lib/source-comedi.c) links it.
comedi_dep = dependency('comedilib')

libwingbench = static_library('wingbench', lib_src,
  include_directories : config_inc,
  dependencies : [basic_dep, filters_dep, expat_dep, inih_dep, jansson_dep, threads_dep, sqlite_dep,
                  comedi_dep],
  gnu_symbol_visibility : 'hidden')

lib_dep = declare_dependency(
  link_with : libwingbench,
  include_directories : include_directories('.'),
  dependencies : [basic_dep, filters_dep, expat_dep, inih_dep, jansson_dep, threads_dep, sqlite_dep,
                  comedi_dep])
