# The forestpilot command line (layer 11: thin, links the library layers).
add_executable(forestpilot
  main.cpp
  features_command.cpp
  train_command.cpp
  sim_command.cpp
  run_options.cpp
  dagger_command.cpp
  eval_command.cpp
  emulate_command.cpp
  vehicle_args.cpp
  drone_command.cpp
  studio_args.cpp
  studio_command.cpp
  completion_command.cpp
)
target_include_directories(forestpilot PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(forestpilot PRIVATE
  forestpilot::control
  forestpilot::drivers
  forestpilot::pilots
  forestpilot::deep
  forestpilot::dagger
  forestpilot::eval
  forestpilot::cluster
  forestpilot::field
  forestpilot::emulators
  forestpilot::studio
  forestpilot::data
  forestpilot::sim
  forestpilot::vision
  opencv_imgcodecs
  CLI11::CLI11
  spdlog::spdlog
  nlohmann_json::nlohmann_json
)
forestpilot_warnings(forestpilot)
forestpilot_sanitize(forestpilot)
forestpilot_precompile(forestpilot forestpilot::dagger CLI11::CLI11)
install(TARGETS forestpilot RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# the bash completion script, generated from the command line's own definition of its options
set(completion ${CMAKE_CURRENT_BINARY_DIR}/forestpilot.bash)
add_custom_command(
  OUTPUT ${completion}
  COMMAND forestpilot completion --out ${completion}
  DEPENDS forestpilot
  COMMENT "Writing the bash completion of forestpilot"
  VERBATIM)
add_custom_target(forestpilot_completion ALL DEPENDS ${completion})
install(FILES ${completion} DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME forestpilot COMPONENT runtime)
