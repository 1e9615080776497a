#pragma once
// The simulated battery pack beside SimVehicle: energy drawn at a power that
// grows with speed while armed, recharged on the ground by a simulated charger.

namespace sf::vehicle {

struct BatteryParams {
  double capacity_wh = 60.0;  ///< usable energy of a full pack
  double initial_percent = 100.0;
  double hover_power_w = 180.0;          ///< drawn while flying at rest
  double power_per_mps2_w = 6.0;         ///< more per (m/s)^2 of speed
  double charge_percent_per_min = 20.0;  ///< on the ground (a simulated charger; 0: none)
};

class SimBattery {
 public:
  explicit SimBattery(const BatteryParams& p = {});
  /// Draws (flying) or charges (on the ground) for dt seconds.
  void update(double dt_s, bool flying, double speed_mps);
  double percent() const { return percent_; }
  double powerW() const { return power_w_; }
  void setPercent(double p);  ///< for tests, fault injection and restarts

 private:
  BatteryParams p_;
  double percent_;
  double power_w_ = 0.0;
};

}  // namespace sf::vehicle
