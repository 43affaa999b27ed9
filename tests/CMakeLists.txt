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
