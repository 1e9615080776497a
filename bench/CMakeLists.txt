# bench: the paper's tables and the simulator's speed, as `safeflight bench ...`.
add_library(sf_bench
  render_bench.cpp
  tracking_bench.cpp
  predictor_eval.cpp
  eval_predictor_command.cpp
  map_command.cpp
  flight.cpp
  planner_benches.cpp
  fly_command.cpp)
target_link_libraries(sf_bench
  PUBLIC sf_sim sf_perception sf_autopilot
  PRIVATE sf_cli sf_io sf_skills nlohmann_json::nlohmann_json safeflight_warnings)
