# planner_core: the paper's system as a pure library (no I/O, no JSON, no sockets).

# Deterministic random numbers shared by the simulator and SimDetector.
add_library(sf_util util/rng.cpp)
target_include_directories(sf_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_util PRIVATE safeflight_warnings)

add_library(sf_geometry geometry/bspline.cpp)
target_include_directories(sf_geometry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_geometry PUBLIC Eigen3::Eigen PRIVATE safeflight_warnings)

# Sensor data types shared by the simulator and, later, a real drone driver.
add_library(sf_sensor INTERFACE)
target_link_libraries(sf_sensor INTERFACE sf_geometry)

# Perception (paper §3.2): detectors, lifting, tracking, prediction, maps.
find_package(octomap REQUIRED)
add_library(sf_perception
  perception/sim_detector.cpp
  perception/udepth_detector.cpp
  perception/nanodet_decoder.cpp
  perception/object_lifter.cpp
  perception/hungarian.cpp
  perception/kalman_filter.cpp
  perception/tracker.cpp
  perception/predictor.cpp
  perception/local_map.cpp
  perception/global_map.cpp
  perception/pipeline.cpp)
target_include_directories(sf_perception PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(sf_perception
  PUBLIC sf_geometry sf_sensor sf_util Threads::Threads
  PRIVATE ${OCTOMAP_LIBRARIES} safeflight_warnings)

# The NanoDet-Plus detector through OpenCV DNN, apart so that the rest of the
# core does not need OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc dnn)
add_library(sf_onnx_detector perception/onnx_detector.cpp)
target_link_libraries(sf_onnx_detector
  PUBLIC sf_perception
  PRIVATE opencv_core opencv_imgproc opencv_dnn safeflight_warnings)

# Planning (paper §3.3): control-point search, NLopt optimization.
find_package(NLopt REQUIRED)
add_library(sf_planning
  planning/segment_checks.cpp
  planning/control_point_search.cpp
  planning/trajectory_optimizer.cpp
  planning/planner.cpp
  planning/global_route.cpp
  planning/phantom_field.cpp
  planning/unseen_reach.cpp
  planning/dodge.cpp
  planning/turn_back.cpp)
target_link_libraries(sf_planning
  PUBLIC sf_perception sf_geometry
  PRIVATE NLopt::nlopt safeflight_warnings)

# Autopilot: one step per frame, perception + replanning + braking.
add_library(sf_autopilot autopilot/autopilot.cpp)
target_link_libraries(sf_autopilot PUBLIC sf_planning sf_perception PRIVATE safeflight_warnings)
