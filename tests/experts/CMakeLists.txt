forestpilot_test(experts_tests
  SOURCES
    cross_section_test.cpp
    expert_pilot_test.cpp
    expert_teacher_test.cpp
  DEPS
    forestpilot::experts
  LABELS experts
)
