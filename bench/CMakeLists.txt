# Benchmarks (Google Benchmark). Run: build/bench/<name> --benchmark_min_time=1
