cmake_minimum_required(VERSION 3.22)
project(forestpilot VERSION 0.1.0 DESCRIPTION "Monocular reactive flight for small drones" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FORESTPILOT_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FORESTPILOT_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(FORESTPILOT_WERROR "Treat warnings as errors" OFF)
# the Python module (python/, docs/python.md); never with the sanitizers
option(FORESTPILOT_BUILD_PYTHON "Build the Python module (pybind11)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer, assertions on whatever the build type (-O1 -g);
# scripts/test.sh builds and tests this way in build-asan/ too
option(FORESTPILOT_SANITIZE "Build with ASan and UBSan, assertions on" OFF)
# precompiled headers for the heaviest headers (cmake/ForestpilotTargets.cmake)
option(FORESTPILOT_PCH "Precompile the heaviest headers" ON)

# every dependency comes from Debian 12 packages (scripts/setup-debian.sh installs them)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video videoio optflow)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math for the Poisson intervals

include(GNUInstallDirs)
include(cmake/ForestpilotTargets.cmake)
# forestpilot/core/version.hpp: the version above, for the library, the command line and Python
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/forestpilot/core/version.hpp @ONLY)

# the layers, lowest first; a layer links only layers listed above it
add_subdirectory(src/forestpilot/core)
add_subdirectory(src/forestpilot/vision)
add_subdirectory(src/forestpilot/learning)
add_subdirectory(src/forestpilot/deep)
add_subdirectory(src/forestpilot/control)
add_subdirectory(src/forestpilot/pilots)
add_subdirectory(src/forestpilot/drivers)
add_subdirectory(src/forestpilot/sim)
add_subdirectory(src/forestpilot/experts)
add_subdirectory(src/forestpilot/emulators)
add_subdirectory(src/forestpilot/data)
add_subdirectory(src/forestpilot/dagger)
add_subdirectory(src/forestpilot/field)
add_subdirectory(src/forestpilot/studio)
add_subdirectory(src/forestpilot/eval)
add_subdirectory(src/forestpilot/cluster)

add_subdirectory(apps)
if(FORESTPILOT_BUILD_TESTS)
  enable_testing()  # before python/, which registers its tests
endif()
if(FORESTPILOT_BUILD_PYTHON AND NOT FORESTPILOT_SANITIZE)
  add_subdirectory(python)
endif()

# ---- install: the command line, the libraries and their headers, the CMake package, the worlds
# (cmake --install build [--prefix P]; the Debian packages of cmake/ForestpilotPackage.cmake)
get_property(layers GLOBAL PROPERTY FORESTPILOT_LAYERS)
add_library(forestpilot_all INTERFACE)  # forestpilot::forestpilot: every layer
add_library(forestpilot::forestpilot ALIAS forestpilot_all)
set_target_properties(forestpilot_all PROPERTIES EXPORT_NAME forestpilot)
target_link_libraries(forestpilot_all INTERFACE ${layers})
install(TARGETS forestpilot_all EXPORT forestpilotTargets COMPONENT development)
install(DIRECTORY src/forestpilot DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT development
        FILES_MATCHING PATTERN "*.hpp" PATTERN "web" EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/include/forestpilot/core/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/forestpilot/core COMPONENT development)
set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/forestpilot)
install(EXPORT forestpilotTargets NAMESPACE forestpilot:: DESTINATION ${config_dir}
        COMPONENT development)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/forestpilotConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/forestpilotConfig.cmake
                              INSTALL_DESTINATION ${config_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/forestpilotConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/forestpilotConfig.cmake
              ${PROJECT_BINARY_DIR}/forestpilotConfigVersion.cmake
        DESTINATION ${config_dir} COMPONENT development)
install(DIRECTORY worlds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/forestpilot/worlds
        COMPONENT runtime)
install(FILES README.md CHANGELOG.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs COMPONENT runtime)
include(cmake/ForestpilotPackage.cmake)

if(FORESTPILOT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(FORESTPILOT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
