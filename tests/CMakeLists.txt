find_package(GTest REQUIRED)
include(GoogleTest)

function(safeflight_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main safeflight_warnings)
  target_compile_definitions(${name} PRIVATE SAFEFLIGHT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30)
endfunction()

safeflight_test(sim_tests
  sim/scenario_test.cpp
  sim/pedestrian_test.cpp
  sim/quadrotor_test.cpp
  sim/rgbd_renderer_test.cpp
  sim/world_test.cpp
  sim/odometry_test.cpp)
target_link_libraries(sim_tests PRIVATE sf_sim)

find_package(PkgConfig REQUIRED)
safeflight_test(app_tests
  app/cli_test.cpp
  app/commands_test.cpp)
target_link_libraries(app_tests PRIVATE sf_app sf_io nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
                                           Threads::Threads)

safeflight_test(perception_tests
  perception/hungarian_test.cpp
  perception/kalman_filter_test.cpp
  perception/tracker_test.cpp
  perception/predictor_test.cpp
  perception/local_map_test.cpp
  perception/rendered_frames_test.cpp
  perception/sim_detector_test.cpp)
target_link_libraries(perception_tests PRIVATE sf_perception sf_sim)

safeflight_test(perception_io_tests
  perception/nanodet_decoder_test.cpp
  perception/global_map_test.cpp
  perception/predictor_real_data_test.cpp)
target_link_libraries(perception_io_tests PRIVATE sf_onnx_detector sf_perception sf_bench)

safeflight_test(planning_tests
  geometry/bspline_test.cpp
  geometry/convex_hull_test.cpp
  planning/planner_test.cpp
  planning/autopilot_test.cpp
  planning/global_route_test.cpp
  planning/phantom_field_test.cpp
  planning/unseen_reach_test.cpp
  planning/dodge_test.cpp
  planning/turn_back_test.cpp)
target_link_libraries(planning_tests PRIVATE sf_planning sf_bench)

safeflight_test(skills_tests
  skills/skill_library_test.cpp
  skills/script_test.cpp
  skills/interpreter_test.cpp
  skills/executor_test.cpp
  skills/safety_test.cpp)
target_link_libraries(skills_tests PRIVATE sf_skills sf_sim_vehicle sf_bench)

# The executor over FakeVehicle: skills and the vehicle interface, no simulator.
safeflight_test(skills_sequencing_tests
  skills/executor_sequencing_test.cpp
  skills/ground_guard_test.cpp
  skills/scene_memory_test.cpp)
target_link_libraries(skills_sequencing_tests PRIVATE sf_skills)

safeflight_test(agent_server_tests
  server/config_test.cpp
  server/http_api_test.cpp
  server/llm_flow_test.cpp
  server/voice_test.cpp
  server/restart_test.cpp
  server/security_test.cpp
  server/atomic_file_test.cpp
  server/flight_loop_test.cpp)
target_link_libraries(agent_server_tests PRIVATE sf_server sf_app PkgConfig::HTTPLIB Threads::Threads)
# The restart test runs the real binary and kills it.
add_dependencies(agent_server_tests safeflight)
target_compile_definitions(agent_server_tests PRIVATE SAFEFLIGHT_BINARY="$<TARGET_FILE:safeflight>")

# The page in Debian's Chromium, driven by Playwright (tests/web; node and the
# npm package are installed by scripts/install-deps.sh).
add_test(NAME web_browser_tests
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/web-tests.sh ${PROJECT_BINARY_DIR})
set_tests_properties(web_browser_tests PROPERTIES TIMEOUT 900 LABELS browser)

# Guards on the tree itself: no include points up the layers, and every C++
# file is as clang-format writes it.
add_test(NAME layers COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh)
add_test(NAME format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
set_tests_properties(layers format PROPERTIES LABELS static)
