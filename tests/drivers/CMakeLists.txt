forestpilot_test(drivers_tests
  SOURCES
    h264_test.cpp
    net_test.cpp
    vehicle_url_test.cpp
    drone_kind_test.cpp
    ardrone2_protocol_test.cpp
    tello_protocol_test.cpp
    fuzz_corpus_test.cpp
    failsafe_test.cpp
    person_keys_test.cpp
    truth_test.cpp
  DEPS
    forestpilot::drivers
    opencv_imgproc
  LABELS drivers
  # sockets, watchdogs and a person's keys, timed by the clock
  REALTIME "UdpSocket.*:TcpStream.*:TcpListener.*:Failsafe.*:PersonAtKeys.*:TerminalKeys.*"
  REALTIME_TIMEOUT 60
)
# GCC 12 at -O3 warns falsely (-Warray-bounds, in libstdc++'s char_traits.h) on this file's
# std::string::replace calls when the standard headers come from the precompiled header
set_source_files_properties(tello_protocol_test.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
