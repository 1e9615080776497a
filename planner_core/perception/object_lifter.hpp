#pragma once
// 2D box + depth + camera pose -> 3D object in the world frame (paper §3.2,
// Fig. 2 a-c). Inside the box, background depth is removed by keeping the
// nearest dominant depth cluster; the visible points lie on the object's front
// surface, so the centroid is pushed back along the viewing direction by an
// estimate of half the object's depth.

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/detection.hpp"
#include "planner_core/sensor/rgbd_frame.hpp"

#include <Eigen/Core>

#include <optional>
#include <vector>

namespace sf::perception {

struct LiftParams {
  int pixel_stride = 2;            ///< sample every n-th pixel in u and v of the box
  double bin_m = 0.1;              ///< depth histogram bin width
  int cluster_gap_bins = 3;        ///< this many empty bins separate two depth clusters
  double dominant_fraction = 0.3;  ///< a nearer cluster wins when it has this share of the largest
  double floor_margin_m = 0.10;    ///< points lower than this above the floor are floor, dropped
  int min_points = 20;             ///< fewer points in the chosen cluster: no object
  /// When, in this share of the cluster's columns or more, the cluster goes on
  /// probe_beyond of the box's height (at least edge_probe_px) above its top
  /// and below its bottom (off the floor), it is a pillar or a wall through the
  /// box, not its object: the object is marked `through_structure`.
  double through_share = 0.5;
  double probe_beyond = 0.25;
  int edge_probe_px = 3;
  /// ... or, the camera lower than low_camera_m (where below the box a
  /// pillar's foot is at the floor), goes on above the top while what the box
  /// holds of it ends lower than min_person_height_m: the box's object is
  /// farther (a person behind the pillar, beyond the depth range).
  double low_camera_m = 0.7;
  double min_person_height_m = 1.4;
  double footprint_long_m = 0.5;   ///< assumed body footprint (a person: shoulders ...
  double footprint_short_m = 0.3;  ///< ... and chest depth), used to correct for the front surface
  /// A box this near the image's left or right border is cut by it: the
  /// object's hidden side is completed to the footprint's mean width.
  int border_px = 2;
  double min_cut_width_m = 0.12;  ///< ... and not lifted when less than this of it shows
};

struct Object3D {
  Eigen::Vector3d centroid_world =
      Eigen::Vector3d::Zero();   ///< centre of the body, z at mid-height
  geometry::Aabb box_world;      ///< the body's extent
  double visible_width_m = 0.0;  ///< extent across the viewing direction (completed when cut)
  int class_id = kClassUnknown;
  float score = 0.0f;
  int points = 0;
  std::int64_t frame_sequence = 0;
  double stamp_s = 0.0;
  Box2D box2d;
  /// What the depth holds in the box goes on above and below it: a pillar or
  /// a wall caught at the box's edge (the person too far to have a depth of
  /// their own, or hidden behind it). Something is there, and the planner
  /// avoids it all the same; it is not counted as a person (docs/perception.md).
  bool through_structure = false;
  /// The box was cut by the image's side border and the object narrower than
  /// a typical body: its centre and extent are completed on the hidden side.
  bool cut_by_border = false;
};

/// Lifts one detection with the frame whose depth it describes; nullopt when the
/// box holds too little valid depth, or is a sliver of its object at the
/// image's border.
std::optional<Object3D> liftDetection(const Detection& det, const sensor::RgbdFrame& frame,
                                      const LiftParams& params = {});

}  // namespace sf::perception
