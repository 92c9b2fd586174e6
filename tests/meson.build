subdir('lib')
subdir('gst')
subdir('tools')
if get_option('examples').allowed()
  subdir('examples')
endif
