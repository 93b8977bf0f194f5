# No logger beyond metrics.csv, which every run writes.
none: {}
