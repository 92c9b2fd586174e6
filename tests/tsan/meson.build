# Under -Db_sanitize=thread: GLib's locks made visible to ThreadSanitizer
# (glib-tsan.c), linked into the GstHarness tests.
tsan_glib = static_library('glib-tsan', 'glib-tsan.c',
  dependencies : [glib_dep, cc.find_library('dl')])
