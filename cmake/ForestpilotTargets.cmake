# Helpers shared by every forestpilot target. Flags are set per target, never directory-wide.

# forestpilot_warnings(<target>): warnings on, and clean.
function(forestpilot_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Wcast-align -Woverloaded-virtual
                                           -Wnull-dereference)
  if(FORESTPILOT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# forestpilot_code_kind(<target> <out>): what a target compiles: "library" (a layer, the Python
# module), "program" (the command line, a benchmark), "test" (a test executable); a precompiled
# header's host (forestpilot_precompile) says the kind of the targets it serves.
function(forestpilot_code_kind target out)
  get_target_property(kind ${target} FORESTPILOT_CODE)
  if(NOT kind)
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      set(kind program)
    else()
      set(kind library)
    endif()
  endif()
  set(${out} ${kind} PARENT_SCOPE)
endfunction()

# forestpilot_test_code(<target>): a test executable's own code, and the host of its precompiled
# header. What a test checks runs in the library's layers, compiled as the build says (-O3 in
# Release); the tests' own code (GoogleTest's macros, set-up, checks) compiles at -O1 there, a
# quarter faster than at -O3 (and at -O0 under the sanitizers, forestpilot_sanitize). GCC 12 at
# -O3 warns falsely (-Warray-bounds, -Wstringop-overflow, inside libstdc++'s char_traits.h) on
# tests' string concatenations and replacements once the standard headers come precompiled; the
# library's own code keeps both warnings.
function(forestpilot_test_code target)
  set_target_properties(${target} PROPERTIES FORESTPILOT_CODE test)
  if(NOT FORESTPILOT_SANITIZE)
    target_compile_options(${target} PRIVATE -O1)
  endif()
  if(FORESTPILOT_PCH AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU"
     AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-array-bounds -Wno-stringop-overflow)
  endif()
endfunction()

# forestpilot_sanitize(<target>): with FORESTPILOT_SANITIZE, AddressSanitizer and
# UndefinedBehaviorSanitizer (the first undefined behaviour ends the program) and assertions on;
# executables also get the sanitizers' run-time options (tests/sanitizers/default_options.cpp).
# Target options follow the build type's flags on the command line, so -O1 and -UNDEBUG win over
# Release's -O3 -DNDEBUG. The library's layers compile at -O1, where their loops run at a useful
# speed; the executables' own code (the tests, the command line, the benchmarks: option parsing,
# set-up and checks) at -O0, which compiles in a third less time. GCC 12 at -O1 with the
# sanitizers warns falsely that std::regex's states (libstdc++'s regex_automaton.h) may be used
# uninitialized; that warning stays on, with -Werror, in the Release build.
function(forestpilot_sanitize target)
  if(FORESTPILOT_SANITIZE)
    set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined
                   -fno-omit-frame-pointer)
    forestpilot_code_kind(${target} kind)
    if(kind STREQUAL "library")
      set(optimize -O1)
    else()
      set(optimize -O0)
    endif()
    # -g1: line tables, all a sanitizer's report needs, at a fraction of full debug information's
    # compile and link time
    target_compile_options(${target} PRIVATE ${optimize} -g1 -UNDEBUG ${sanitizers}
                                             -Wno-maybe-uninitialized)
    # tests that fly in real time (the emulators) shorten their flights under the sanitizers
    target_compile_definitions(${target} PRIVATE FORESTPILOT_SANITIZED=1)
    target_link_options(${target} PRIVATE ${sanitizers})
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      target_sources(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizers/default_options.cpp)
    endif()
  endif()
endfunction()

# forestpilot_precompile(<target> <deps...>): precompiled headers (FORESTPILOT_PCH), so that a
# translation unit does not parse the heaviest headers again: the standard library's most used ones,
# OpenCV's core and nlohmann-json (every layer links forestpilot::core, which brings both), Eigen for
# targets that link a layer from `learning` up (or Eigen itself), GoogleTest for tests and CLI11 for
# the command line. A file still includes what it uses, as if there were none (-DFORESTPILOT_PCH=OFF).
# Targets of one kind (forestpilot_code_kind) with the same headers share one precompiled header,
# compiled once per build by a host target of its own (forestpilot_pch_<kind>_<headers>): GCC takes
# a precompiled header only with the flags it was made with (optimization, position-independent
# code, the dependencies' definitions), and a kind's targets have the same.
set(FORESTPILOT_PCH_COMMON <algorithm> <chrono> <cmath> <cstdint> <functional> <map> <memory>
                           <optional> <sstream> <string> <string_view> <vector>
                           <opencv2/core.hpp> <nlohmann/json.hpp>)
function(forestpilot_precompile target)
  if(NOT FORESTPILOT_PCH)
    return()
  endif()
  set(headers ${FORESTPILOT_PCH_COMMON})
  set(deps opencv_core nlohmann_json::nlohmann_json)
  forestpilot_code_kind(${target} kind)
  set(host forestpilot_pch_${kind})
  get_property(eigen_layers GLOBAL PROPERTY FORESTPILOT_EIGEN_LAYERS)
  foreach(dep IN LISTS ARGN)
    if(dep STREQUAL "Eigen3::Eigen" OR dep IN_LIST eigen_layers)
      list(APPEND headers <Eigen/Core>)
      list(APPEND deps Eigen3::Eigen)
      string(APPEND host _eigen)
      break()
    endif()
  endforeach()
  if(ARGN MATCHES "GTest::")
    list(APPEND headers <gtest/gtest.h>)
    list(APPEND deps GTest::gtest)
    string(APPEND host _gtest)
  endif()
  if(ARGN MATCHES "CLI11::")
    list(APPEND headers <CLI/CLI.hpp>)
    list(APPEND deps CLI11::CLI11)
    string(APPEND host _cli11)
  endif()
  # options of the target alone (forestpilot_layer's OPTIONS) make a host of their own
  get_target_property(own_options ${target} FORESTPILOT_OWN_OPTIONS)
  if(own_options)
    string(MAKE_C_IDENTIFIER "${own_options}" suffix)
    string(APPEND host _${suffix})
  endif()
  if(NOT TARGET ${host})
    add_library(${host} OBJECT ${PROJECT_SOURCE_DIR}/cmake/pch_host.cpp)
    set_target_properties(${host} PROPERTIES FORESTPILOT_CODE ${kind})
    if(kind STREQUAL "library")
      set_target_properties(${host} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    elseif(kind STREQUAL "test")
      forestpilot_test_code(${host})
    endif()
    target_compile_features(${host} PRIVATE cxx_std_20)
    target_link_libraries(${host} PRIVATE ${deps})
    if(own_options)
      target_compile_options(${host} PRIVATE ${own_options})
    endif()
    forestpilot_warnings(${host})
    forestpilot_sanitize(${host})
    target_precompile_headers(${host} PRIVATE ${headers})
  endif()
  target_precompile_headers(${target} REUSE_FROM ${host})
endfunction()

# forestpilot_layer(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...] [OPTIONS ...] [NO_PCH]):
# one static library per layer, aliased as forestpilot::<name>, and installed as that target of the
# CMake package (cmake/forestpilotConfig.cmake.in: find_package(forestpilot)). Position-independent,
# so that a shared library or a Python module can link it. NO_PCH: without the shared precompiled
# header, for a layer whose dependencies define macros of their own on the command line (LibTorch's
# -D_GLIBCXX_USE_CXX11_ABI), which GCC refuses a precompiled header made without.
function(forestpilot_layer name)
  cmake_parse_arguments(ARG "NO_PCH" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;OPTIONS" ${ARGN})
  add_library(forestpilot_${name} STATIC ${ARG_SOURCES})
  if(ARG_OPTIONS)  # compile options of this layer alone
    target_compile_options(forestpilot_${name} PRIVATE ${ARG_OPTIONS})
    set_target_properties(forestpilot_${name} PROPERTIES FORESTPILOT_OWN_OPTIONS "${ARG_OPTIONS}")
  endif()
  add_library(forestpilot::${name} ALIAS forestpilot_${name})
  set_target_properties(forestpilot_${name} PROPERTIES EXPORT_NAME ${name}
                                                       POSITION_INDEPENDENT_CODE ON)
  target_include_directories(forestpilot_${name} PUBLIC
                             $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                             $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(forestpilot_${name} PUBLIC cxx_std_20)
  target_link_libraries(forestpilot_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  forestpilot_warnings(forestpilot_${name})
  forestpilot_sanitize(forestpilot_${name})
  # a layer that links Eigen, or a layer that does, exposes Eigen to the layers above it
  foreach(dep IN LISTS ARG_PUBLIC_DEPS)
    get_property(eigen_layers GLOBAL PROPERTY FORESTPILOT_EIGEN_LAYERS)
    if(dep STREQUAL "Eigen3::Eigen" OR dep IN_LIST eigen_layers)
      set_property(GLOBAL APPEND PROPERTY FORESTPILOT_EIGEN_LAYERS forestpilot::${name})
      break()
    endif()
  endforeach()
  if(NOT ARG_NO_PCH)
    forestpilot_precompile(forestpilot_${name} ${ARG_PUBLIC_DEPS} ${ARG_PRIVATE_DEPS})
  endif()
  install(TARGETS forestpilot_${name} EXPORT forestpilotTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development)
  set_property(GLOBAL APPEND PROPERTY FORESTPILOT_LAYERS forestpilot_${name})
endfunction()

# forestpilot_test(<name> SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s]
#                  [SLOW <filter> SLOW_TIMEOUT s] [REALTIME <filter> REALTIME_TIMEOUT s]):
# one GoogleTest executable, each of its tests a CTest test. Filters are GoogleTest's
# (Suite.*:Other.Name), and a test is in one group only:
#   (the rest)  CPU-bound: each takes one of the machine's cores (CTest's resource "cores", which
#               scripts/ctest.sh sizes to the machine) and runs at a lower priority (nice 10), so that
#               a real-time test beside it keeps its pace; limit TIMEOUT (default 60 s)
#   SLOW        CPU-bound and long by nature (full-scale statistics): limit SLOW_TIMEOUT
#   REALTIME    in real time (emulators on loopback, servers, sockets, a person's keys): mostly
#               waiting, they run beside the CPU-bound tests (resource "realtime"), not instead of one;
#               limit REALTIME_TIMEOUT
# Each limit is near the test's own time, so that a hang costs a minute, not the run. With
# FORESTPILOT_SANITIZE the limits are three times longer. On a clean clone, before CTest has timed
# anything, the slow and real-time tests start first (their COST), so that none is left to run alone
# at the end.
function(forestpilot_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;SLOW;SLOW_TIMEOUT;REALTIME;REALTIME_TIMEOUT"
                        "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/test_priority.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
                             FORESTPILOT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  forestpilot_test_code(${name})
  forestpilot_warnings(${name})
  forestpilot_sanitize(${name})
  forestpilot_precompile(${name} ${ARG_DEPS} GTest::gtest)

  set(scale 1)
  if(FORESTPILOT_SANITIZE)
    set(scale 3)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 60)
  endif()
  set(rest "")
  foreach(group SLOW REALTIME)
    if(ARG_${group})
      string(APPEND rest ":${ARG_${group}}")
      if(NOT ARG_${group}_TIMEOUT)
        message(FATAL_ERROR "forestpilot_test(${name}): ${group} needs ${group}_TIMEOUT")
      endif()
    endif()
  endforeach()
  set(cpu_bound RESOURCE_GROUPS "cores:1" ENVIRONMENT "FORESTPILOT_TEST_NICE=10")
  # One label per test, its parts joined by "-" ("field-realtime": `ctest -L realtime` and `-L
  # field` both select it): gtest_discover_tests writes a list value as separate arguments, which
  # shifts every property after it (CMake issue 17812), so a list of labels would lose the limit,
  # the resource and the priority.
  string(REPLACE ";" "-" label "${ARG_LABELS}")
  math(EXPR limit "${ARG_TIMEOUT} * ${scale}")
  if(rest STREQUAL "")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES LABELS "${label}" TIMEOUT ${limit} ${cpu_bound})
  else()
    string(SUBSTRING "${rest}" 1 -1 rest)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${rest}"
      PROPERTIES LABELS "${label}" TIMEOUT ${limit} ${cpu_bound})
  endif()
  if(ARG_SLOW)
    set(filter "${ARG_SLOW}")
    if(ARG_REALTIME)
      set(filter "${ARG_SLOW}-${ARG_REALTIME}")
    endif()
    math(EXPR limit "${ARG_SLOW_TIMEOUT} * ${scale}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${filter}"
      PROPERTIES LABELS "${label}-slow" TIMEOUT ${limit} COST ${limit} ${cpu_bound})
  endif()
  if(ARG_REALTIME)
    math(EXPR limit "${ARG_REALTIME_TIMEOUT} * ${scale}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${ARG_REALTIME}"
      PROPERTIES LABELS "${label}-realtime" TIMEOUT ${limit} COST ${limit}
                 RESOURCE_GROUPS "realtime:1")
  endif()
endfunction()

# forestpilot_bench(<name> SOURCES ... DEPS ...): one Google Benchmark executable.
function(forestpilot_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  # not in `all`: the target `benchmarks` builds them (scripts/build.sh does by default; the test
  # command does not, and CI builds them after it, .ci/run)
  add_executable(${name} EXCLUDE_FROM_ALL ${ARG_SOURCES})
  add_dependencies(benchmarks ${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  forestpilot_warnings(${name})
  forestpilot_sanitize(${name})
  forestpilot_precompile(${name} ${ARG_DEPS})
endfunction()
