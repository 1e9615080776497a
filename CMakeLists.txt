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
option(SAFEFLIGHT_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SAFEFLIGHT_FUZZ "Build the libFuzzer targets (clang)" OFF)

if(SAFEFLIGHT_SANITIZE)
  # Any undefined behaviour stops the program (a test then fails), as a
  # memory error does.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(SAFEFLIGHT_WALL_CLOCK_SCALE=40)
endif()
if(SAFEFLIGHT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SAFEFLIGHT_FUZZ needs clang (libFuzzer): CXX=clang++")
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# httplib listens with a backlog of 5 by default: a burst of clients
# connecting at once loses SYNs and waits a second for the retry. Set for
# every translation unit alike (the library is header-only).
add_compile_definitions(CPPHTTPLIB_LISTEN_BACKLOG=128)

# Warnings for the project's own targets only.
add_library(safeflight_warnings INTERFACE)
target_compile_options(safeflight_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                                                     -Wnon-virtual-dtor -Wconversion-null)

# Module targets, in dependency order (docs/architecture.md): planner_core <- sim
# <- vehicle <- skills <- server, bench <- app (skills sees vehicle.hpp only).
add_subdirectory(planner_core)
add_subdirectory(sim)
add_subdirectory(vehicle)
add_subdirectory(skills)
add_subdirectory(bench)
add_subdirectory(server)
add_subdirectory(app)

if(SAFEFLIGHT_BUILD_TESTS OR SAFEFLIGHT_FUZZ)
  enable_testing()
endif()
if(SAFEFLIGHT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(SAFEFLIGHT_FUZZ)
  add_subdirectory(fuzz)
endif()
