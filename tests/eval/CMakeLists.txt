forestpilot_test(eval_tests
  SOURCES
    metrics_test.cpp
    evaluate_test.cpp
    report_test.cpp
    reproduce_test.cpp
    beyond_test.cpp
  DEPS
    forestpilot::eval
    SQLite::SQLite3
    nlohmann_json::nlohmann_json
  LABELS eval
  # small but whole runs of reproduce, beyond and the report
  SLOW "Beyond.TinyRun*:Reproduce.TinyRun*:Report.SmallRun*"
  SLOW_TIMEOUT 400
)

# scripts/pool_evaluations.py pools evaluations with the intervals metrics_test.cpp checks in C++:
# 10 failures in 360 m give 36.0 [19.6, 75.1] m, none in 400 m at least 108.4 m.
set(POOL ${PROJECT_SOURCE_DIR}/scripts/pool_evaluations.py)
set(EVALS ${CMAKE_CURRENT_SOURCE_DIR}/evaluations)
add_test(NAME pool_evaluations
         COMMAND /usr/bin/python3 ${POOL} ${EVALS}/part-1.json ${EVALS}/part-2.json)
set_tests_properties(pool_evaluations PROPERTIES LABELS eval TIMEOUT 30 RESOURCE_GROUPS "cores:1"
  PASS_REGULAR_EXPRESSION "^360 m, 10 failures: 36\\.0 \\[19\\.6, 75\\.1\\] m per failure")
add_test(NAME pool_evaluations_none COMMAND /usr/bin/python3 ${POOL} ${EVALS}/none.json)
set_tests_properties(pool_evaluations_none PROPERTIES LABELS eval TIMEOUT 30 RESOURCE_GROUPS "cores:1"
  PASS_REGULAR_EXPRESSION "^400 m, 0 failures: none \\[108\\.4, inf\\] m per failure")
add_test(NAME pool_evaluations_bad_file COMMAND /usr/bin/python3 ${POOL} ${EVALS}/missing.json)
set_tests_properties(pool_evaluations_bad_file PROPERTIES LABELS eval WILL_FAIL TRUE TIMEOUT 30
                     RESOURCE_GROUPS "cores:1")
add_test(NAME pool_evaluations_newer_version
         COMMAND /usr/bin/python3 ${POOL} ${EVALS}/part-1.json ${EVALS}/newer-version.json)
set_tests_properties(pool_evaluations_newer_version PROPERTIES LABELS eval TIMEOUT 30
  RESOURCE_GROUPS "cores:1"
  PASS_REGULAR_EXPRESSION "newer-version.json: evaluation file version 2; this script reads version 1")

# scripts/imitation_errors.py on a recording the test writes
add_test(NAME imitation_errors
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/imitation_errors_test.py
                 ${PROJECT_SOURCE_DIR}/scripts/imitation_errors.py)
set_tests_properties(imitation_errors PROPERTIES LABELS eval TIMEOUT 30 RESOURCE_GROUPS "cores:1")
