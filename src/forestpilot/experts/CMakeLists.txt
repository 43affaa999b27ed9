# experts: the simulated expert pilot. It reads the simulator's ground truth (links sim) and
# implements the header-only Pilot interface of control/pilot.hpp.
forestpilot_layer(experts
  SOURCES
    cross_section.cpp
    expert_pilot.cpp
  PUBLIC_DEPS
    forestpilot::sim
)
