subdir('lib')
subdir('gst')
subdir('tools')
subdir('fuzz')
if get_option('examples').allowed()
  subdir('examples')
endif
