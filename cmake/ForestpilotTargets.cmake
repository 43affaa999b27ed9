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

# forestpilot_sanitize(<target>): with FORESTPILOT_SANITIZE, AddressSanitizer and
# UndefinedBehaviorSanitizer (the first undefined behaviour ends the program) and assertions on;
# executables also get the sanitizers' run-time options (tests/sanitizers/default_options.cpp).
# Target options follow the build type's flags on the command line, so -O1 and -UNDEBUG win over
# Release's -O3 -DNDEBUG. GCC 12 at -O1 with the sanitizers warns falsely that std::regex's states
# (libstdc++'s regex_automaton.h) may be used uninitialized; that warning stays on, with -Werror, in
# the Release build.
function(forestpilot_sanitize target)
  if(FORESTPILOT_SANITIZE)
    set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined
                   -fno-omit-frame-pointer)
    target_compile_options(${target} PRIVATE -O1 -g -UNDEBUG ${sanitizers} -Wno-maybe-uninitialized)
    # tests that fly in real time (the emulators) shorten their flights under the sanitizers
    target_compile_definitions(${target} PRIVATE FORESTPILOT_SANITIZED=1)
    target_link_options(${target} PRIVATE ${sanitizers})
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      target_sources(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizers/default_options.cpp)
    endif()
  endif()
endfunction()

# forestpilot_layer(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...]):
# one static library per layer, aliased as forestpilot::<name>, and installed as that target of the
# CMake package (cmake/forestpilotConfig.cmake.in: find_package(forestpilot)). Position-independent,
# so that a shared library or a Python module can link it.
function(forestpilot_layer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(forestpilot_${name} STATIC ${ARG_SOURCES})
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
  install(TARGETS forestpilot_${name} EXPORT forestpilotTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development)
  set_property(GLOBAL APPEND PROPERTY FORESTPILOT_LAYERS forestpilot_${name})
endfunction()

# forestpilot_test(<name> SOURCES ... DEPS ...): one GoogleTest executable registered with CTest.
function(forestpilot_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
                             FORESTPILOT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  forestpilot_warnings(${name})
  forestpilot_sanitize(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# forestpilot_bench(<name> SOURCES ... DEPS ...): one Google Benchmark executable.
function(forestpilot_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  forestpilot_warnings(${name})
  forestpilot_sanitize(${name})
endfunction()
