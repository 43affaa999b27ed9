# Benchmarks (Google Benchmark), one thread. Run: build/bench/<name> --benchmark_min_time=0.5
# Built by the target `benchmarks` (scripts/build.sh builds it with `all`).
add_custom_target(benchmarks)
forestpilot_bench(features_bench SOURCES features_bench.cpp DEPS forestpilot::vision opencv_imgproc)
forestpilot_bench(control_bench SOURCES control_bench.cpp
                  DEPS forestpilot::control forestpilot::learning opencv_imgproc)
forestpilot_bench(sim_bench SOURCES sim_bench.cpp DEPS forestpilot::sim)
forestpilot_bench(experts_bench SOURCES experts_bench.cpp DEPS forestpilot::experts)
forestpilot_bench(learning_bench SOURCES learning_bench.cpp DEPS forestpilot::data)
forestpilot_bench(drivers_bench SOURCES drivers_bench.cpp
                  DEPS forestpilot::drivers forestpilot::vision forestpilot::learning forestpilot::sim)
forestpilot_bench(deep_bench SOURCES deep_bench.cpp
                  DEPS forestpilot::deep forestpilot::control forestpilot::pilots)
