# Tests mirror src/forestpilot/: tests/<layer>/<file>_test.cpp tests src/forestpilot/<layer>/<file>.cpp.
add_subdirectory(core)
add_subdirectory(vision)
add_subdirectory(learning)
add_subdirectory(deep)
add_subdirectory(control)
add_subdirectory(pilots)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(experts)
add_subdirectory(data)
add_subdirectory(dagger)
add_subdirectory(field)
add_subdirectory(studio)
add_subdirectory(eval)
add_subdirectory(cluster)
add_subdirectory(apps)
add_subdirectory(package)

# No function of the library or the command line over 150 lines (scripts/function_lengths.py)
add_test(NAME function_lengths
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/function_lengths.py
                 ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/apps)
set_tests_properties(function_lengths PROPERTIES LABELS style TIMEOUT 30 RESOURCE_GROUPS "cores:1")

# scripts/check-disk.sh: a need no disk meets is an error naming the folder and what to free; a
# small one passes
add_test(NAME check_disk_too_small
         COMMAND sh -c "\"$0\" \"$1\" 2000000000 \"a test's build\" 2>&1; echo \"exit status $?\""
                 ${PROJECT_SOURCE_DIR}/scripts/check-disk.sh ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(check_disk_too_small PROPERTIES LABELS style TIMEOUT 30
  RESOURCE_GROUPS "cores:1"
  PASS_REGULAR_EXPRESSION "error: .*/tests has [0-9]+ MB free, and a test's build needs about 2000000000 MB; free some room.*exit status 1")
add_test(NAME check_disk_enough
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-disk.sh ${CMAKE_CURRENT_BINARY_DIR} 1 "a test")
set_tests_properties(check_disk_enough PROPERTIES LABELS style TIMEOUT 30 RESOURCE_GROUPS "cores:1")
