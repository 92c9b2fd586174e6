# sample data and generator
