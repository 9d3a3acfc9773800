# A program outside the project that uses the installed dloplan as any user would:
# find_package, then link the imported targets. tests/consumer/run.sh installs the build into
# a prefix and builds this against it (ctest "install_and_consume").
cmake_minimum_required(VERSION 3.22)
project(dloplan_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(dloplan 0.2 REQUIRED COMPONENTS render)

add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE dloplan::dloplan dloplan::render)
