# The default: no logger beside metrics.csv, which every run writes (reports and resume read it).
none: {}
