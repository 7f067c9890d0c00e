# Benchmarks (built when TOONKIT_BENCH is on).
