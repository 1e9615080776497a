# bench: the paper's tables and the simulator's speed, as `safeflight bench ...`.
add_library(sf_bench render_bench.cpp)
target_link_libraries(sf_bench
  PUBLIC sf_sim
  PRIVATE sf_cli nlohmann_json::nlohmann_json safeflight_warnings)
