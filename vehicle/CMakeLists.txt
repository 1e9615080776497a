# vehicle: the seam a drone plugs into (vehicle.hpp, header only) and
# SimVehicle, the simulated one (world, camera, detector, autopilot, battery).
add_library(sf_vehicle INTERFACE)
target_include_directories(sf_vehicle INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(sf_vehicle INTERFACE sf_autopilot)

add_library(sf_sim_vehicle sim_vehicle.cpp sim_battery.cpp)
target_link_libraries(sf_sim_vehicle
  PUBLIC sf_vehicle sf_sim sf_autopilot
  PRIVATE safeflight_warnings)
