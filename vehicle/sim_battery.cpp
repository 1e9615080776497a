#include "vehicle/sim_battery.hpp"

#include <algorithm>

namespace sf::vehicle {

SimBattery::SimBattery(const BatteryParams& p) : p_(p), percent_(p.initial_percent) {}

void SimBattery::setPercent(double p) {
  percent_ = std::clamp(p, 0.0, 100.0);
}

void SimBattery::update(double dt, bool flying, double speed) {
  if (flying) {
    power_w_ = p_.hover_power_w + p_.power_per_mps2_w * speed * speed;
    const double used_wh = power_w_ * dt / 3600.0;
    percent_ = std::max(0.0, percent_ - 100.0 * used_wh / p_.capacity_wh);
  } else {
    power_w_ = 0.0;
    percent_ = std::min(100.0, percent_ + p_.charge_percent_per_min * dt / 60.0);
  }
}

}  // namespace sf::vehicle
