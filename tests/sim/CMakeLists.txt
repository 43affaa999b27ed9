forestpilot_test(sim_tests
  SOURCES
    obstacle_test.cpp
    dynamics_test.cpp
    world_test.cpp
    renderer_test.cpp
    sim_vehicle_test.cpp
  DEPS
    forestpilot::sim
    Threads::Threads
  LABELS sim
)
target_compile_definitions(sim_tests PRIVATE FORESTPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
