find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(sim_tests
  sim/scenario_test.cpp)
target_link_libraries(sim_tests PRIVATE sf_sim GTest::gtest_main safeflight_warnings)
target_compile_definitions(sim_tests PRIVATE SAFEFLIGHT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(sim_tests)
