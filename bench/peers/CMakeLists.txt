# rksp_ompl_peer: OMPL's control planners as peers of rksp in the benchmark harness.
# Built by bench/peers/build.sh against Debian's libompl-dev (OMPL 1.5).
cmake_minimum_required(VERSION 3.16)
project(rksp_ompl_peer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(ompl REQUIRED)

add_executable(rksp_ompl_peer
  src/main.cpp src/problem.cpp src/world.cpp src/models.cpp src/kinematic.cpp
  src/closed_loop.cpp src/setup.cpp)
target_include_directories(rksp_ompl_peer PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(rksp_ompl_peer PRIVATE ${OMPL_LIBRARIES} ${CMAKE_DL_LIBS})
target_compile_definitions(rksp_ompl_peer PRIVATE RKSP_OMPL_VERSION="${OMPL_VERSION}")
target_compile_options(rksp_ompl_peer PRIVATE -Wall -Wextra)
