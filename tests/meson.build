subdir('lib')
subdir('gst')
