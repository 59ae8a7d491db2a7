# A toy simulator outside the hetuav tree: it finds the installed client library and drives
# one episode against a running hetuav-server (tests/consumer/run.sh builds and runs it).
cmake_minimum_required(VERSION 3.25)
project(hetuav_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(hetuavClient 0.1 REQUIRED)
add_executable(toy_sim main.cpp)
target_link_libraries(toy_sim PRIVATE hetuav::client)
