#pragma once
// UDepthDetector: the depth-only obstacle detector the paper compares against
// (its Methods II/III, after Lin et al. 2020 and Xu et al. 2023). Depth pixels
// are histogrammed per image column into inverse-depth bins (a U-disparity map:
// stereo noise is constant in disparity, so one bin width fits every range);
// cells with enough pixels to be a tall object are obstacles. The nearest
// obstacle cell of each column gives the front surface; runs of columns whose
// front depth changes smoothly, cut by jumps in depth, are objects, and objects
// of a person's size and shape (width, depth extent, standing on the floor, no
// taller than a person) become boxes. It knows no classes. A U-map's connected
// components merge a person 0.5 m from a wall with the wall's streak (paper
// Fig. 5 d-e); the front profile separates them by the depth step at the
// person's edge (docs/perception.md).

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
      0.8;                   ///< a U-map cell is an obstacle when its pixels span this height
  double min_jump_m = 0.15;  ///< a front-depth step larger than this (and than ...
  double jump_per_m = 0.04;  ///< ... this share of the depth) separates two objects
  double depth_sigma_per_m2 = 0.0042;  ///< the camera's depth noise, sigma = this * z^2
  double surface_sigmas = 2.0;         ///< a pixel is on a column's front surface within ...
  double min_surface_tol_m = 0.12;     ///< ... this many sigmas, and at least this
  double min_line_tol_m = 0.05;        ///< a front point farther than this (and than ...
  double line_tol_per_m = 0.01;        ///< ... this share of the depth) from a line splits it
  double wall_piece_m = 1.0;           ///< a straight piece this long is an object of its own
  double min_width_m = 0.2, max_width_m = 1.2;  ///< accepted obstacle width (a pair side by side)
  double max_depth_extent_m = 0.8;              ///< deeper objects are walls seen at a slant
  double min_height_m = 1.0;                    ///< the object's top above the floor: at least ...
  double max_height_m = 2.05;   ///< ... and at most a person's (a pillar is seen above)
  double tallest_top_m = 1.95;  ///< cut by the image's top edge at this height: taller than anyone
  double max_bottom_m = 0.6;    ///< its lowest point, when the image shows the feet
};

/// One object of the front profile, accepted or not (for tests and tuning).
struct UDepthCandidate {
  int u0 = 0, u1 = 0;
  double z_near_m = 0, z_far_m = 0;
  double width_m = 0;
  double height_m = 0, bottom_m = 0;
  bool person_shaped = false;
};

class UDepthDetector final : public Detector {
 public:
  explicit UDepthDetector(const UDepthParams& params = {}) : params_(params) {}
  std::vector<Detection> detect(const sensor::RgbdFrame& frame) override;
  std::string_view name() const override { return "UDepthDetector"; }
  /// The last frame's objects, those rejected by size or shape included.
  const std::vector<UDepthCandidate>& lastCandidates() const { return detail_; }

 private:
  UDepthParams params_;
  std::vector<float> umap_;
  std::vector<UDepthCandidate> detail_;
  std::vector<double> col_top_h_;
  std::vector<int> col_top_v_;
};

}  // namespace sf::perception
