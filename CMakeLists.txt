cmake_minimum_required(VERSION 3.22)
project(safeflight VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SAFEFLIGHT_BUILD_TESTS "Build the GoogleTest suite" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# Warnings for the project's own targets only.
add_library(safeflight_warnings INTERFACE)
target_compile_options(safeflight_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     -Wnon-virtual-dtor -Wconversion-null)

# Module targets, in dependency order: geometry <- sensor <- sim ; server on top.
add_subdirectory(planner_core)
add_subdirectory(sim)
add_subdirectory(bench)
add_subdirectory(skills)
add_subdirectory(server)

if(SAFEFLIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
