# skills: the vetted skill library, scripts, the mission executor, the safety
# monitor, feedback and the builtin interpreter. It flies a vehicle::Vehicle
# and never includes sim/: it cannot tell a simulated vehicle from a real one.
# The interpreter's words are skills/lexicon.json, compiled in.
set(SAFEFLIGHT_LEXICON_FILE ${CMAKE_CURRENT_SOURCE_DIR}/lexicon.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SAFEFLIGHT_LEXICON_FILE})
file(READ ${SAFEFLIGHT_LEXICON_FILE} SAFEFLIGHT_LEXICON_JSON)
configure_file(lexicon_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/lexicon_data.cpp @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/lexicon_data.cpp
                            PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)

add_library(sf_skills
  skill_library.cpp
  script.cpp
  scene_memory.cpp
  feedback.cpp
  safety.cpp
  ground_guard.cpp
  executor.cpp
  lexicon.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/lexicon_data.cpp
  interpreter.cpp)
target_link_libraries(sf_skills
  PUBLIC sf_vehicle sf_autopilot nlohmann_json::nlohmann_json
  PRIVATE safeflight_warnings)
