subdir('lib')
subdir('gst')
if get_option('examples').allowed()
  subdir('examples')
endif
