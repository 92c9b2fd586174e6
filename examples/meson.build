# examples (issue 4)
