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

# forestpilot_layer(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...]):
# one static library per layer, aliased as forestpilot::<name>.
function(forestpilot_layer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(forestpilot_${name} STATIC ${ARG_SOURCES})
  add_library(forestpilot::${name} ALIAS forestpilot_${name})
  target_include_directories(forestpilot_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
  target_compile_features(forestpilot_${name} PUBLIC cxx_std_20)
  target_link_libraries(forestpilot_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  forestpilot_warnings(forestpilot_${name})
endfunction()

# forestpilot_test(<name> SOURCES ... DEPS ...): one GoogleTest executable registered with CTest.
function(forestpilot_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
                             FORESTPILOT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  forestpilot_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

# forestpilot_bench(<name> SOURCES ... DEPS ...): one Google Benchmark executable.
function(forestpilot_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  forestpilot_warnings(${name})
endfunction()
