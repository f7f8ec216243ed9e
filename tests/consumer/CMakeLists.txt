# A separate project that uses the installed runtime library as any robot's code would
# (tests/cli/install_consumer.sh installs into a temporary prefix and builds this).
cmake_minimum_required(VERSION 3.25)
project(gain_tuner_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(gain_tuner CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_compile_options(consumer PRIVATE -Wall -Wextra -Werror)
target_link_libraries(consumer PRIVATE gain_tuner::runtime)
