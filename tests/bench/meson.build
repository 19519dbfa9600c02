# benchmarks: programs that print figures, run by hand
