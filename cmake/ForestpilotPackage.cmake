# The Debian packages (CPack): cmake --build build --target package, or scripts/package.sh.
#
#   forestpilot          the command line, its bash completion, the example worlds and the docs;
#                        its shared-library dependencies found by dpkg-shlibdeps
#   libforestpilot-dev   the layers' static libraries, their headers and the CMake package
#                        (find_package(forestpilot)); depends on the -dev packages they link
#
# `apt install ./forestpilot_*.deb ./libforestpilot-dev_*.deb` pulls every dependency.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME forestpilot)
set(CPACK_PACKAGE_VENDOR forestpilot)
set(CPACK_PACKAGE_CONTACT "forestpilot maintainers <forestpilot@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime development)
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
    "forestpilot (= ${PROJECT_VERSION}), cmake, pkg-config, libopencv-dev, libopencv-contrib-dev, libeigen3-dev, libopenblas-dev, libsqlite3-dev, libyaml-cpp-dev, nlohmann-json3-dev, libspdlog-dev, libboost-dev, libavcodec-dev, libavutil-dev, libswscale-dev, libcpp-httplib-dev")

include(CPack)
