#pragma once
// UDepthDetector: the depth-only obstacle detector the paper compares against
// (its Methods II/III, after Lin et al. 2020 and Xu et al. 2023). Depth pixels
// are histogrammed per image column into inverse-depth bins (a U-disparity map:
// stereo noise is constant in disparity, so one bin width fits every range);
// cells with enough pixels to be a tall object are grouped into connected
// components, and components of person-like size become boxes. It knows no
// classes, and an object close to a wall merges with the wall's streak in the
// map (paper Fig. 5 d-e): that is the weakness the RGB path fixes.

#include "planner_core/perception/detection.hpp"

#include <vector>

namespace sf::perception {

struct UDepthParams {
  int column_group_px = 2;             ///< image columns per U-map column
  int row_stride_px = 2;               ///< rows sampled per column
  double inv_depth_bin_per_m = 0.008;  ///< U-map bin width in 1/z (about 2 sigma of D435i noise)
  double floor_margin_m = 0.15;        ///< ignore points this close to the floor ...
  double top_m = 2.3;                  ///< ... and above this height
  double min_column_height_m =
      0.8;  ///< a U-map cell is an obstacle when its pixels span this height
  double min_width_m = 0.2, max_width_m = 1.2;  ///< accepted obstacle width
  double max_depth_extent_m = 1.0;              ///< deeper components are walls seen at a slant
  double min_height_m = 1.0, max_height_m = 2.5;
};

class UDepthDetector final : public Detector {
 public:
  explicit UDepthDetector(const UDepthParams& params = {}) : params_(params) {}
  std::vector<Detection> detect(const sensor::RgbdFrame& frame) override;
  std::string_view name() const override { return "UDepthDetector"; }

 private:
  UDepthParams params_;
  std::vector<float> umap_;
  std::vector<int> labels_;
};

}  // namespace sf::perception
