// Colours for visualisation: a categorical palette for part / branch ids, continuous colour maps
// for scalar fields, and the skeleton-coordinate colouring of the thesis (Fig. 4.1: hue from the
// branch, brightness from the arc-length parameter along it). All colours are RGB in [0,1].
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace xparam {

/// Colour of category `id`: the first nine are the Tableau-10 hues (without grey), further ids
/// are picked greedily as far as possible (CIELAB distance) from all earlier ones among mid-light,
/// saturated colours, so neighbouring ids stay distinct well beyond 30. Negative ids (unassigned)
/// are neutral grey. Deterministic.
Eigen::Vector3d categorical_color(int id);
/// #ids by 3.
Eigen::MatrixXd categorical_colors(const std::vector<int>& ids);

enum class ColorMap {
  kViridis,   ///< perceptually uniform dark blue -> green -> yellow
  kTurbo,     ///< rainbow-like dark blue -> cyan -> green -> yellow -> red
  kCoolWarm,  ///< diverging blue -> light grey -> red (signed fields, centre at 0.5)
  kGrey,      ///< black -> white
};
/// "viridis", "turbo", "coolwarm", "grey"; throws std::invalid_argument otherwise.
ColorMap parse_color_map(const std::string& name);

/// The colour at t in [0,1] (clamped; NaN gives mid grey).
Eigen::Vector3d colormap(double t, ColorMap map = ColorMap::kViridis);
/// Per-value colours (#values by 3) with `lo` mapped to 0 and `hi` to 1; non-finite values are
/// grey. If lo == hi every finite value gets the middle colour.
Eigen::MatrixXd scalar_colors(const Eigen::VectorXd& values, ColorMap map, double lo, double hi);
/// The same with lo, hi = the smallest and largest finite value.
Eigen::MatrixXd scalar_colors(const Eigen::VectorXd& values, ColorMap map = ColorMap::kViridis);

/// Skeleton-coordinate colour: the branch's categorical colour, dark at s = 0 (the branch's
/// first node), the pure colour at s = 0.5 and light at s = 1. `bands` > 0 darkens every other
/// of `bands` equal slices along the branch (the thesis' slice pictures). Branch < 0: grey.
Eigen::Vector3d skeleton_coordinate_color(int branch, double s, int bands = 0);
/// Per vertex (#V by 3) from its branch and normalised parameter s in [0,1].
Eigen::MatrixXd skeleton_coordinate_colors(const std::vector<int>& vertex_branch,
                                           const std::vector<double>& vertex_s, int bands = 0);
/// Per vertex from its branch and arc length t along it; s = t / branch_length[branch].
/// Throws std::invalid_argument if the arrays disagree or a branch id is out of range.
Eigen::MatrixXd skeleton_coordinate_colors(const std::vector<int>& vertex_branch,
                                           const std::vector<double>& vertex_t,
                                           const std::vector<double>& branch_length, int bands = 0);

/// HSV (h in [0,1) wrapping, s, v in [0,1]) to RGB.
Eigen::Vector3d hsv_to_rgb(double h, double s, double v);

}  // namespace xparam
