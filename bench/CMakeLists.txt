# bench: the benchmark and experiment library (one simulated flight and its
# outcome, predictor evaluation on real tracks, statistics, plots). No command
# line and no server: the entries are app/benchmarks/.
add_library(sf_bench
  flight.cpp
  mission.cpp
  predictor_eval.cpp)
target_link_libraries(sf_bench
  PUBLIC sf_sim_vehicle sf_sim sf_perception sf_autopilot sf_skills
  PRIVATE safeflight_warnings)
