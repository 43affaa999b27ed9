forestpilot_test(drivers_tests
  SOURCES
    h264_test.cpp
    rtp_h264_test.cpp
    net_test.cpp
    vehicle_url_test.cpp
    drone_kind_test.cpp
    ardrone2_protocol_test.cpp
    tello_protocol_test.cpp
    mavlink_protocol_test.cpp
    mavlink_log_test.cpp
    mavlink_link_test.cpp
    camera_source_test.cpp
    serial_port_test.cpp
    fuzz_corpus_test.cpp
    failsafe_test.cpp
    person_keys_test.cpp
    truth_test.cpp
  DEPS
    forestpilot::drivers
    opencv_imgproc
    opencv_videoio
  LABELS drivers
  # sockets, watchdogs and a person's keys, timed by the clock
  REALTIME "UdpSocket.*:TcpStream.*:TcpListener.*:Failsafe.*:PersonAtKeys.*:TerminalKeys.*:MavlinkLink.*:CameraSource.*:SerialPort.*"
  REALTIME_TIMEOUT 120
)
