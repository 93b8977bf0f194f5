# metrics.csv only (always written: reports and resume read it).
csv: {}
