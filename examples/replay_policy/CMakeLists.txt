# A program of your own on forestpilot's installed library:
#
#     cmake -S examples/replay_policy -B build-example -DCMAKE_PREFIX_PATH=/usr   # or your prefix
#     cmake --build build-example
#     build-example/replay_policy policy.json flight.db
cmake_minimum_required(VERSION 3.22)
project(replay_policy LANGUAGES CXX)

find_package(forestpilot 0.1 REQUIRED)

add_executable(replay_policy replay_policy.cpp)
target_link_libraries(replay_policy PRIVATE forestpilot::forestpilot)
target_compile_options(replay_policy PRIVATE -Wall -Wextra)
