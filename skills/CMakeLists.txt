# skills: the vetted skill library, scripts, the mission executor, feedback and
# the builtin interpreter.
add_library(sf_skills
  skill_library.cpp
  script.cpp
  scene_memory.cpp
  feedback.cpp
  sim_flight.cpp
  safety.cpp
  executor.cpp
  interpreter.cpp
  drawing.cpp)
target_link_libraries(sf_skills
  PUBLIC sf_autopilot sf_sim nlohmann_json::nlohmann_json
  PRIVATE safeflight_warnings)
