# sim: the world the planner flies in when no drone is attached.
add_library(sf_sim
  scenario.cpp
  pedestrian.cpp
  quadrotor.cpp
  rgbd_renderer.cpp
  world.cpp
  odometry.cpp)
target_link_libraries(sf_sim
  PUBLIC sf_geometry sf_sensor sf_util
  PRIVATE nlohmann_json::nlohmann_json safeflight_warnings)
