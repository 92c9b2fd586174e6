cc = meson.get_compiler('c')
if get_option('b_sanitize').contains('thread')
  subdir('tsan')
endif
subdir('lib')
subdir('gst')
subdir('tools')
subdir('fuzz')
if get_option('examples').allowed()
  subdir('examples')
endif
