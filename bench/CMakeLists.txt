# Benchmarks (Google Benchmark). Run: build/bench/<name> --benchmark_min_time=1
forestpilot_bench(learning_bench SOURCES learning_bench.cpp DEPS forestpilot::data)
