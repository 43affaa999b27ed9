# Tests mirror src/forestpilot/: tests/<layer>/<file>_test.cpp tests src/forestpilot/<layer>/<file>.cpp.
add_subdirectory(core)
add_subdirectory(vision)
add_subdirectory(learning)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(experts)
add_subdirectory(data)
add_subdirectory(apps)
