# experts: the simulated expert pilot and teacher. It reads the simulator's ground truth (links sim)
# and implements the header-only Pilot and Teacher interfaces of control/pilot.hpp and
# control/teacher.hpp.
forestpilot_layer(experts
  SOURCES
    cross_section.cpp
    expert_pilot.cpp
    expert_teacher.cpp
  PUBLIC_DEPS
    forestpilot::sim
)
