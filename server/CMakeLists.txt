# server: the agent server library (config, providers, event hub, store, agent,
# HTTP API). No command line: that is app/.

find_package(CURL REQUIRED)
find_package(SQLite3 REQUIRED)
# Debian's sphinxbase.pc names an include folder that does not exist
# (/usr/include/sphinxbase), so the imported target is made by hand.
pkg_check_modules(POCKETSPHINX REQUIRED pocketsphinx sphinxbase)
add_library(sf_pocketsphinx INTERFACE)
foreach(dir ${POCKETSPHINX_INCLUDE_DIRS})
  if(EXISTS ${dir})
    target_include_directories(sf_pocketsphinx SYSTEM INTERFACE ${dir})
  endif()
endforeach()
target_link_libraries(sf_pocketsphinx INTERFACE ${POCKETSPHINX_LINK_LIBRARIES})

# Atomic file writes (temporary file, sync, rename), for the agent's records
# and for app/'s logs, plots and images.
add_library(sf_files agent/atomic_file.cpp)
target_include_directories(sf_files PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_files PRIVATE safeflight_warnings)

# The OpenAPI description is docs/openapi.json, compiled in.
set(SAFEFLIGHT_OPENAPI_FILE ${PROJECT_SOURCE_DIR}/docs/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SAFEFLIGHT_OPENAPI_FILE})
file(READ ${SAFEFLIGHT_OPENAPI_FILE} SAFEFLIGHT_OPENAPI_JSON)
configure_file(agent/openapi.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp
                            PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)

add_library(sf_server
  agent/config.cpp
  agent/confirmation.cpp
  agent/log.cpp
  agent/event_hub.cpp
  agent/http_client.cpp
  agent/audio.cpp
  agent/transcriber.cpp
  agent/spoken_commands.cpp
  agent/provider.cpp
  agent/store.cpp
  agent/mission_book.cpp
  agent/flight_loop.cpp
  agent/agent.cpp
  agent/requests.cpp
  agent/http_api.cpp
  agent/drawing.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/openapi.cpp)
target_include_directories(sf_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_server
  PUBLIC sf_skills sf_sim_vehicle sf_files nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::HTTPLIB CURL::libcurl SQLite::SQLite3 sf_pocketsphinx sf_util
          safeflight_warnings)
