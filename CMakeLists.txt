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
# AddressSanitizer + UndefinedBehaviorSanitizer, assertions on whatever the build type (-O1 -g);
# scripts/test.sh builds and tests this way in build-asan/ too
option(FORESTPILOT_SANITIZE "Build with ASan and UBSan, assertions on" OFF)

# every dependency comes from Debian 12 packages (scripts/setup-debian.sh installs them)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video optflow)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math for the Poisson intervals

include(cmake/ForestpilotTargets.cmake)

# the layers, lowest first; a layer links only layers listed above it
add_subdirectory(src/forestpilot/core)
add_subdirectory(src/forestpilot/vision)
add_subdirectory(src/forestpilot/learning)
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

add_subdirectory(apps)

if(FORESTPILOT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
  add_subdirectory(tests)
endif()

if(FORESTPILOT_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
