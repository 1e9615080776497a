# app: the one `safeflight` executable: the command line, paths, PNG output,
# every subcommand and every benchmark entry. Nothing below includes app/.

add_library(sf_cli cli.cpp)
target_include_directories(sf_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(sf_cli PUBLIC SAFEFLIGHT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(sf_cli PRIVATE safeflight_warnings)

add_library(sf_io png_io.cpp)
target_link_libraries(sf_io PUBLIC sf_sensor PRIVATE sf_files PNG::PNG safeflight_warnings)

# The subcommands and benchmark entries, as a library so that tests run them
# in-process.
add_library(sf_app
  commands/render.cpp
  commands/serve.cpp
  commands/run.cpp
  commands/fly.cpp
  commands/flight_log.cpp
  commands/map.cpp
  commands/eval_predictor.cpp
  commands/bench.cpp
  benchmarks/render_bench.cpp
  benchmarks/tracking_bench.cpp
  benchmarks/planner_benches.cpp
  benchmarks/missions_bench.cpp
  benchmarks/chat_bench.cpp
  benchmarks/voice_bench.cpp
  benchmarks/load_bench.cpp)
target_link_libraries(sf_app
  PUBLIC sf_cli
  PRIVATE sf_server sf_bench sf_skills sf_sim sf_perception sf_io PkgConfig::HTTPLIB
          nlohmann_json::nlohmann_json Threads::Threads safeflight_warnings)

add_executable(safeflight main.cpp)
target_link_libraries(safeflight PRIVATE sf_app sf_sim safeflight_warnings)
# The binary sits at the top of the build folder: build/safeflight.
set_target_properties(safeflight PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
