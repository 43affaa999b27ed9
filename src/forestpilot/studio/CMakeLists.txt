# The studio (layer 9c): a person teaching through a browser; relabelling recorded flights at a
# third of real time, the live view with takeover, DAgger waiting for a person (docs/teaching.md).
# The page (web/) is compiled into the library: the binary serves it with nothing installed.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

set(web_files
  ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/web/studio.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/studio.css
)
set(assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
add_custom_command(
  OUTPUT ${assets_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${assets_cpp} "-DFILES=${web_files}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web_assets.cmake
  DEPENDS ${web_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web_assets.cmake
  COMMENT "Embedding the studio's page"
  VERBATIM)

forestpilot_layer(studio
  SOURCES
    relabel.cpp
    live_view.cpp
    server.cpp
    teaching.cpp
    ${assets_cpp}
  PUBLIC_DEPS
    forestpilot::data
    forestpilot::drivers
    forestpilot::dagger
  PRIVATE_DEPS
    PkgConfig::HTTPLIB
    nlohmann_json::nlohmann_json
    opencv_imgcodecs
)
