// Linked into every executable of a FORESTPILOT_SANITIZE build (cmake/ForestpilotTargets.cmake):
// the sanitizers' run-time options, so that CTest, test discovery, a test's child `forestpilot`
// process and a run by hand all check the same. ASAN_OPTIONS and UBSAN_OPTIONS in the environment
// still override them.
extern "C" {

// Use of a returned function's stack frame; dynamic initializers that read a global of another
// translation unit before it is initialized.
const char* __asan_default_options() {
  return "detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1";
}

// Where the undefined behaviour happened, not only the line.
const char* __ubsan_default_options() {
  return "print_stacktrace=1";
}
}
