# planner_core: the paper's system as a pure library (no I/O, no JSON, no sockets).

add_library(sf_geometry INTERFACE)
target_include_directories(sf_geometry INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_geometry INTERFACE Eigen3::Eigen)

# Sensor data types shared by the simulator and, later, a real drone driver.
add_library(sf_sensor INTERFACE)
target_link_libraries(sf_sensor INTERFACE sf_geometry)
