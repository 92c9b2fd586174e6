# GstHarness tests of the element (issue 3)
