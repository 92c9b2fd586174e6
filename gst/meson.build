# the boregrid element (issue 3)
