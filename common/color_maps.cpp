#include "common/color_maps.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace xparam {
namespace {

using Eigen::Vector3d;

Vector3d hex(unsigned v) { return Vector3d((v >> 16) & 0xff, (v >> 8) & 0xff, v & 0xff) / 255.0; }

// sRGB in [0,1] -> CIELAB (D65).
Vector3d to_lab(const Vector3d& rgb) {
  auto lin = [](double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); };
  const double r = lin(rgb[0]), g = lin(rgb[1]), b = lin(rgb[2]);
  const double x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
  const double y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
  const double z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
  auto f = [](double t) {
    return t > 216.0 / 24389.0 ? std::cbrt(t) : (24389.0 / 27.0 * t + 16.0) / 116.0;
  };
  const double fx = f(x), fy = f(y), fz = f(z);
  return Vector3d(116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz));
}

constexpr int kPaletteSize = 256;

// Greedy max-min palette in CIELAB over a fixed candidate grid, seeded with Tableau-10.
const std::vector<Vector3d>& palette() {
  static const std::vector<Vector3d> colors = [] {
    std::vector<Vector3d> out;
    for (unsigned v : {0x1f77b4u, 0xff7f0eu, 0x2ca02cu, 0xd62728u, 0x9467bdu, 0x8c564bu, 0xe377c2u,
                       0xbcbd22u, 0x17becfu})
      out.push_back(hex(v));
    // Candidates: a 16^3 RGB grid limited to mid lightness and some chroma, so that shading
    // keeps them recognisable.
    std::vector<Vector3d> cand, cand_lab;
    const int n = 16;
    for (int r = 0; r < n; ++r)
      for (int g = 0; g < n; ++g)
        for (int b = 0; b < n; ++b) {
          const Vector3d c(r / double(n - 1), g / double(n - 1), b / double(n - 1));
          const Vector3d lab = to_lab(c);
          const double chroma = std::hypot(lab[1], lab[2]);
          if (lab[0] < 40 || lab[0] > 82 || chroma < 30 || chroma > 90) continue;
          cand.push_back(c);
          cand_lab.push_back(lab);
        }
    std::vector<double> dmin(cand.size(), std::numeric_limits<double>::infinity());
    auto update = [&](const Vector3d& c) {
      const Vector3d lab = to_lab(c);
      for (size_t i = 0; i < cand.size(); ++i)
        dmin[i] = std::min(dmin[i], (cand_lab[i] - lab).norm());
    };
    for (const auto& c : out) update(c);
    while (static_cast<int>(out.size()) < kPaletteSize) {
      size_t best = 0;
      for (size_t i = 1; i < cand.size(); ++i)
        if (dmin[i] > dmin[best]) best = i;  // first maximum: deterministic
      out.push_back(cand[best]);
      update(cand[best]);
    }
    return out;
  }();
  return colors;
}

struct Stop {
  double t;
  unsigned rgb;
};

Vector3d interpolate(const Stop* stops, int n, double t) {
  if (t <= stops[0].t) return hex(stops[0].rgb);
  for (int i = 1; i < n; ++i)
    if (t <= stops[i].t) {
      const double u = (t - stops[i - 1].t) / (stops[i].t - stops[i - 1].t);
      return (1 - u) * hex(stops[i - 1].rgb) + u * hex(stops[i].rgb);
    }
  return hex(stops[n - 1].rgb);
}

const Stop kViridis[] = {{0.000, 0x440154}, {0.125, 0x472c7a}, {0.250, 0x3b518b},
                         {0.375, 0x2c718e}, {0.500, 0x21908d}, {0.625, 0x27ad81},
                         {0.750, 0x5cc863}, {0.875, 0xaadc32}, {1.000, 0xfde725}};
const Stop kCoolWarm[] = {
    {0.00, 0x3b4cc0}, {0.25, 0x7b9ff9}, {0.50, 0xdddcdc}, {0.75, 0xf49a7b}, {1.00, 0xb40426}};

// Polynomial approximation of Google's Turbo colour map.
Vector3d turbo(double x) {
  const double x2 = x * x, x3 = x2 * x, x4 = x2 * x2, x5 = x4 * x;
  const double r = 0.13572138 + 4.61539260 * x - 42.66032258 * x2 + 132.13108234 * x3 -
                   152.94239396 * x4 + 59.28637943 * x5;
  const double g = 0.09140261 + 2.19418839 * x + 4.84296658 * x2 - 14.18503333 * x3 +
                   4.27729857 * x4 + 2.82956604 * x5;
  const double b = 0.10667330 + 12.64194608 * x - 60.58204836 * x2 + 110.36276771 * x3 -
                   89.90310912 * x4 + 27.34824973 * x5;
  return Vector3d(r, g, b).cwiseMax(0.0).cwiseMin(1.0);
}

const Vector3d kGrey(0.6, 0.6, 0.6);

}  // namespace

Eigen::Vector3d categorical_color(int id) {
  if (id < 0) return kGrey;
  const auto& p = palette();
  return p[static_cast<size_t>(id) % p.size()];
}

Eigen::MatrixXd categorical_colors(const std::vector<int>& ids) {
  Eigen::MatrixXd c(static_cast<Eigen::Index>(ids.size()), 3);
  for (size_t i = 0; i < ids.size(); ++i)
    c.row(static_cast<Eigen::Index>(i)) = categorical_color(ids[i]).transpose();
  return c;
}

ColorMap parse_color_map(const std::string& name) {
  if (name == "viridis") return ColorMap::kViridis;
  if (name == "turbo") return ColorMap::kTurbo;
  if (name == "coolwarm") return ColorMap::kCoolWarm;
  if (name == "grey" || name == "gray") return ColorMap::kGrey;
  throw std::invalid_argument("unknown colour map \"" + name +
                              "\" (known: viridis, turbo, coolwarm, grey)");
}

Eigen::Vector3d colormap(double t, ColorMap map) {
  if (std::isnan(t)) return Vector3d::Constant(0.5);
  t = std::clamp(t, 0.0, 1.0);
  switch (map) {
    case ColorMap::kViridis:
      return interpolate(kViridis, 9, t);
    case ColorMap::kTurbo:
      return turbo(t);
    case ColorMap::kCoolWarm:
      return interpolate(kCoolWarm, 5, t);
    case ColorMap::kGrey:
      return Vector3d::Constant(t);
  }
  return Vector3d::Constant(t);
}

Eigen::MatrixXd scalar_colors(const Eigen::VectorXd& values, ColorMap map, double lo, double hi) {
  Eigen::MatrixXd c(values.size(), 3);
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    const double v = values[i];
    Vector3d col;
    if (!std::isfinite(v))
      col = kGrey;
    else if (!(hi != lo))
      col = colormap(0.5, map);
    else
      col = colormap((v - lo) / (hi - lo), map);
    c.row(i) = col.transpose();
  }
  return c;
}

Eigen::MatrixXd scalar_colors(const Eigen::VectorXd& values, ColorMap map) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (Eigen::Index i = 0; i < values.size(); ++i)
    if (std::isfinite(values[i])) {
      lo = std::min(lo, values[i]);
      hi = std::max(hi, values[i]);
    }
  if (!(lo <= hi)) lo = hi = 0;
  return scalar_colors(values, map, lo, hi);
}

Eigen::Vector3d skeleton_coordinate_color(int branch, double s, int bands) {
  if (branch < 0 || !std::isfinite(s)) return kGrey;
  s = std::clamp(s, 0.0, 1.0);
  const Vector3d base = categorical_color(branch);
  Vector3d c = s < 0.5 ? Vector3d(base * (0.25 + 1.5 * s))
                       : Vector3d(base + (Vector3d::Ones() - base) * (1.2 * (s - 0.5)));
  if (bands > 0) {
    const int slice = std::min(bands - 1, static_cast<int>(std::floor(s * bands)));
    if (slice % 2 == 1) c *= 0.7;
  }
  return c.cwiseMax(0.0).cwiseMin(1.0);
}

Eigen::MatrixXd skeleton_coordinate_colors(const std::vector<int>& vertex_branch,
                                           const std::vector<double>& vertex_s, int bands) {
  if (vertex_branch.size() != vertex_s.size())
    throw std::invalid_argument(
        "skeleton_coordinate_colors: " + std::to_string(vertex_branch.size()) + " branches but " +
        std::to_string(vertex_s.size()) + " parameters");
  Eigen::MatrixXd c(static_cast<Eigen::Index>(vertex_s.size()), 3);
  for (size_t i = 0; i < vertex_s.size(); ++i)
    c.row(static_cast<Eigen::Index>(i)) =
        skeleton_coordinate_color(vertex_branch[i], vertex_s[i], bands).transpose();
  return c;
}

Eigen::MatrixXd skeleton_coordinate_colors(const std::vector<int>& vertex_branch,
                                           const std::vector<double>& vertex_t,
                                           const std::vector<double>& branch_length, int bands) {
  if (vertex_branch.size() != vertex_t.size())
    throw std::invalid_argument(
        "skeleton_coordinate_colors: " + std::to_string(vertex_branch.size()) + " branches but " +
        std::to_string(vertex_t.size()) + " arc lengths");
  std::vector<double> s(vertex_t.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const int b = vertex_branch[i];
    if (b >= static_cast<int>(branch_length.size()))
      throw std::invalid_argument("skeleton_coordinate_colors: vertex " + std::to_string(i) +
                                  " has branch " + std::to_string(b) + " of " +
                                  std::to_string(branch_length.size()));
    const double len = b >= 0 ? branch_length[static_cast<size_t>(b)] : 0.0;
    s[i] = len > 0 ? vertex_t[i] / len : 0.5;
  }
  return skeleton_coordinate_colors(vertex_branch, s, bands);
}

Eigen::Vector3d hsv_to_rgb(double h, double s, double v) {
  h = h - std::floor(h);
  s = std::clamp(s, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0);
  const double h6 = h * 6.0;
  const int i = std::min(5, static_cast<int>(std::floor(h6)));
  const double f = h6 - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0:
      return Vector3d(v, t, p);
    case 1:
      return Vector3d(q, v, p);
    case 2:
      return Vector3d(p, v, t);
    case 3:
      return Vector3d(p, q, v);
    case 4:
      return Vector3d(t, p, v);
    default:
      return Vector3d(v, p, q);
  }
}

}  // namespace xparam
