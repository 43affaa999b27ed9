# The Python module: `import forestpilot` (docs/python.md). pybind11 and numpy from Debian
# (pybind11-dev, python3-dev, python3-numpy). The package is assembled in build/python/, so
# PYTHONPATH=build/python imports it from a build tree; it installs into Debian's dist-packages.
# Not built with the sanitizers: an instrumented module would need ASan preloaded into Python.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  # Debian's Python, where python3-numpy and python3-pytest are (not another one first on PATH)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 REQUIRED CONFIG)

set(package_dir ${PROJECT_BINARY_DIR}/python/forestpilot)
pybind11_add_module(forestpilot_python MODULE NO_EXTRAS module.cpp)  # no LTO: as the libraries
set_target_properties(forestpilot_python PROPERTIES OUTPUT_NAME _forestpilot
                      LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_link_libraries(forestpilot_python PRIVATE forestpilot::dagger forestpilot::deep forestpilot::data
                      forestpilot::experts forestpilot::sim forestpilot::vision)
forestpilot_warnings(forestpilot_python)

# the pure-Python part of the package, next to the extension
set(python_sources forestpilot/__init__.py)
foreach(file IN LISTS python_sources)
  configure_file(${file} ${PROJECT_BINARY_DIR}/python/${file} COPYONLY)
endforeach()

set(FORESTPILOT_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where the Python package installs, under the prefix (Debian's dist-packages by default)")
install(TARGETS forestpilot_python LIBRARY DESTINATION ${FORESTPILOT_PYTHON_INSTALL_DIR}/forestpilot
        COMPONENT python)
install(FILES ${python_sources} DESTINATION ${FORESTPILOT_PYTHON_INSTALL_DIR}/forestpilot
        COMPONENT python)

if(FORESTPILOT_BUILD_TESTS)
  # one CTest test per file, so that they run side by side: the module's API, and docs/python.md
  foreach(suite IN ITEMS forestpilot docs)
    add_test(NAME python_${suite}
      COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python
              FORESTPILOT=$<TARGET_FILE:forestpilot> FORESTPILOT_SOURCE_DIR=${PROJECT_SOURCE_DIR}
              ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider --durations=5
              ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${suite}.py
              --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-${suite})
    set_tests_properties(python_${suite} PROPERTIES LABELS python TIMEOUT 300 COST 120
                         RESOURCE_GROUPS "cores:1")
  endforeach()
endif()

# the Python the module is built for, for the Debian package's dependency
set(FORESTPILOT_PYTHON_VERSION ${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR} PARENT_SCOPE)
math(EXPR next_minor "${Python3_VERSION_MINOR} + 1")
set(FORESTPILOT_PYTHON_NEXT_VERSION ${Python3_VERSION_MAJOR}.${next_minor} PARENT_SCOPE)
