# The Debian packages (CPack): cmake --build build --target package, or scripts/package.sh.
#
#   forestpilot          the command line, its bash completion, the example worlds and the docs;
#                        its shared-library dependencies found by dpkg-shlibdeps
#   libforestpilot-dev   the layers' static libraries, their headers and the CMake package
#                        (find_package(forestpilot)); depends on the -dev packages they link
#   python3-forestpilot  `import forestpilot` for Debian's python3 (docs/python.md); depends on
#                        python3-numpy and the shared libraries of its extension
#
# `apt install ./dist/*.deb` pulls every dependency.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME forestpilot)
set(CPACK_PACKAGE_VENDOR forestpilot)
# who answers for the packages you build: set your own name and address when you publish them
set(FORESTPILOT_PACKAGE_MAINTAINER "forestpilot developers <forestpilot@localhost>" CACHE STRING
    "Maintainer field of the Debian packages")
set(CPACK_PACKAGE_CONTACT "${FORESTPILOT_PACKAGE_MAINTAINER}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime development)
if(TARGET forestpilot_python)
  list(APPEND CPACK_COMPONENTS_ALL python)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME forestpilot)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION
    "Learn and fly monocular reactive control for small drones (Ross et al., ICRA 2013)
 forestpilot trains a linear controller on visual features of one forward camera with DAgger in
 an embedded forest simulator, evaluates it, and flies it on an AR.Drone 2.0 or a Tello.")

set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_NAME libforestpilot-dev)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_DEVELOPMENT_DESCRIPTION
    "forestpilot's C++ library: features, policies, simulator, drivers and DAgger
 Static libraries, headers and the CMake package: find_package(forestpilot) gives
 forestpilot::forestpilot and one forestpilot::<layer> target per layer.")
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_DEPENDS
    "forestpilot (= ${PROJECT_VERSION}), cmake, pkg-config, libopencv-dev, libopencv-contrib-dev, libeigen3-dev, libopenblas-dev, libsqlite3-dev, libyaml-cpp-dev, nlohmann-json3-dev, libspdlog-dev, libboost-dev, libavcodec-dev, libavutil-dev, libswscale-dev, libcpp-httplib-dev, libopenmpi-dev, libxgboost-dev, libtorch-dev")

set(CPACK_DEBIAN_PYTHON_PACKAGE_NAME python3-forestpilot)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS
    "python3 (>= ${FORESTPILOT_PYTHON_VERSION}), python3 (<< ${FORESTPILOT_PYTHON_NEXT_VERSION}), python3-numpy")
set(CPACK_COMPONENT_PYTHON_DESCRIPTION
    "forestpilot's Python module: features, policies, simulator and recordings with numpy
 import forestpilot: the feature extractor on numpy frames, policy files, training, the forest
 simulator as an environment in the Gymnasium API's shape, recordings as numpy arrays.")

include(CPack)
