# skills: the vetted skill library, scripts, the mission executor, the safety
# monitor, feedback and the builtin interpreter. It flies a vehicle::Vehicle
# and never includes sim/: it cannot tell a simulated vehicle from a real one.
add_library(sf_skills
  skill_library.cpp
  script.cpp
  scene_memory.cpp
  feedback.cpp
  safety.cpp
  ground_guard.cpp
  executor.cpp
  interpreter.cpp)
target_link_libraries(sf_skills
  PUBLIC sf_vehicle sf_autopilot nlohmann_json::nlohmann_json
  PRIVATE safeflight_warnings)
