forestpilot_test(field_tests
  SOURCES
    drone_flight_test.cpp
    emulator_equivalence_test.cpp
    drone_dagger_test.cpp
    fake_drone_test.cpp
    mavlink_emulator_test.cpp
  DEPS
    forestpilot::field
    forestpilot::emulators
    forestpilot::eval
    forestpilot::data
    opencv_videoio
  LABELS field
  # a policy trained, then flown through both emulators; every drone flight is in real time
  REALTIME "EmulatorEquivalence.APolicy*:DroneDagger.*:EveryDrone/DroneFlight.*:MavlinkEmulator.*"
  REALTIME_TIMEOUT 600
)
