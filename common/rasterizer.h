// A small deterministic software renderer (no display, no GPU): orthographic views of triangle
// meshes, line sets, point sets and text labels, composited into one RGBA image and written as
// PNG.
//
// Per view: triangles are scan-converted into a z-buffer at `supersample` times the output
// resolution (box-filtered down, i.e. antialiased), shaded with ambient + Lambert diffuse + a
// little Blinn-Phong specular from a light near the camera (smooth: per-sample interpolated
// vertex normals; flat: face normals; unlit: colours as given). Translucent meshes (alpha < 1)
// are drawn after everything opaque, triangle by triangle from back to front, blended over what
// lies behind them. Lines (thick, round-capped) and points (discs with an outline) are drawn
// either with the depth test or on top of the surfaces; labels (an embedded 5x7 bitmap font:
// digits, letters, a few signs) always on top. Everything runs single-threaded in a fixed
// order, so the same scene gives byte-identical images.
//
// Camera convention (fixed world axes, principal axes are not used): `front` looks along -Z
// (camera at +Z, +Y up), `back` from -Z, `side` from +X, `left` from -X, `top` from +Y (+Z
// toward the bottom of the image), `bottom` from -Y, `iso` from (+1,+1,+1) with +Y up. The
// projection is orthographic, fitted to the scene (or to `RenderOptions::fit_box`).
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace xparam {

/// 8-bit RGBA image, rows top to bottom. rgba has 4 * width * height bytes.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;

  Image() = default;
  /// A width x height image filled with `color` (RGB in [0,1]) and `alpha` (in [0,1]).
  Image(int width, int height, const Eigen::Vector3d& color = Eigen::Vector3d::Ones(),
        double alpha = 1.0);
  bool empty() const { return width <= 0 || height <= 0; }
  std::uint8_t* at(int x, int y) { return &rgba[4 * (static_cast<size_t>(y) * width + x)]; }
  const std::uint8_t* at(int x, int y) const {
    return &rgba[4 * (static_cast<size_t>(y) * width + x)];
  }
  /// The pixel's RGB in [0,1].
  Eigen::Vector3d rgb(int x, int y) const;
};

enum class Shading {
  kSmooth,  ///< per-sample interpolated vertex normals (area-weighted), lit
  kFlat,    ///< face normals, lit
  kUnlit,   ///< colours exactly as given (colour maps, 2D embeddings)
};

/// A triangle mesh to draw.
struct RenderMesh {
  Eigen::MatrixXd V;  ///< #V by 3 vertex positions
  Eigen::MatrixXi F;  ///< #F by 3 vertex indices
  /// #V by 3 per-vertex colours in [0,1] (interpolated), or #F by 3 per-face colours
  /// (`face_colors` wins when both are given); neither: `color` everywhere.
  Eigen::MatrixXd vertex_colors;
  Eigen::MatrixXd face_colors;
  Eigen::Vector3d color = Eigen::Vector3d(0.78, 0.79, 0.82);
  double alpha = 1.0;  ///< opacity in [0,1]; below 1 the mesh is blended back to front
  Shading shading = Shading::kSmooth;
  /// Optional procedural checkerboard: #V by 2 texture coordinates, interpolated per sample.
  /// Cell (floor(u*cells) + floor(v*cells)) odd is darkened by `checker_contrast`.
  Eigen::MatrixXd uv;
  double checker_cells = 0;  ///< cells per unit of u and v; 0: off
  double checker_contrast = 0.6;
  /// Wireframe overlay: every triangle edge as a depth-tested line.
  bool wireframe = false;
  Eigen::Vector3d wire_color = Eigen::Vector3d(0.15, 0.15, 0.15);
  double wire_width = 1.0;  ///< output pixels
};

/// A 2D embedding (e.g. a disk parameterisation) as a flat mesh at z = 0, to be seen from the
/// "front" view: UV #V by 2 (or #V by 3, z ignored), F #F by 3. Unlit, light grey, with the
/// triangle edges drawn (wireframe).
RenderMesh flat_mesh(const Eigen::MatrixXd& UV, const Eigen::MatrixXi& F);

/// Line segments between points, round-capped, `width` output pixels wide.
struct RenderLines {
  Eigen::MatrixXd P;       ///< #P by 3 points
  Eigen::MatrixXi E;       ///< #E by 2 point indices
  Eigen::MatrixXd colors;  ///< #E by 3 per-segment colours, or empty: `color`
  Eigen::Vector3d color = Eigen::Vector3d(0.1, 0.1, 0.1);
  double width = 2.0;
  bool on_top = false;  ///< ignore the surfaces' depth (still occlude each other)
};

/// Round points (discs) with an optional darker outline.
struct RenderPoints {
  Eigen::MatrixXd P;       ///< #P by 3 positions
  Eigen::MatrixXd colors;  ///< #P by 3 per-point colours, or empty: `color`
  Eigen::Vector3d color = Eigen::Vector3d(0.85, 0.1, 0.1);
  double radius = 4.0;   ///< output pixels
  double outline = 1.0;  ///< outline width in output pixels (0: none)
  Eigen::Vector3d outline_color = Eigen::Vector3d(0.05, 0.05, 0.05);
  bool on_top = true;
};

/// A short text (digits, letters, - + . , : / _ # % ( ) = space) at a 3D position, always on
/// top, with a halo in `halo_color` for legibility. Lower-case letters are drawn as capitals.
struct RenderLabel {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::string text;
  Eigen::Vector3d color = Eigen::Vector3d(0.05, 0.05, 0.05);
  Eigen::Vector3d halo_color = Eigen::Vector3d(1, 1, 1);
  int scale = 2;  ///< output pixels per font pixel (the font is 5x7)
  /// Offset of the text's lower-left corner from the projected position, output pixels
  /// (x right, y up).
  Eigen::Vector2d offset = Eigen::Vector2d(4, 4);
};

struct RenderScene {
  std::vector<RenderMesh> meshes;
  std::vector<RenderLines> lines;
  std::vector<RenderPoints> points;
  std::vector<RenderLabel> labels;
};

/// A camera direction. `toward_camera`: from the scene toward the camera; `up`: the world
/// direction that appears upward (made orthogonal to toward_camera).
struct View {
  std::string name;
  Eigen::Vector3d toward_camera = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
};

/// The names accepted by named_view, in a fixed order.
const std::vector<std::string>& view_names();
/// front, back, side, left, top, bottom, iso (see the header comment). Throws
/// std::invalid_argument for another name.
View named_view(const std::string& name);
/// "front,side,iso" -> views. Throws std::invalid_argument naming an unknown or empty entry.
std::vector<View> parse_views(const std::string& comma_separated);

struct RenderOptions {
  int width = 800;  ///< whole image, all views
  int height = 600;
  std::vector<View> views = {named_view("front")};
  /// Views are laid out in a grid of this many columns; 0: choose the column count that makes
  /// the scene largest (one row when that is as good).
  int columns = 0;
  /// All views use one scale (sizes comparable across views); otherwise each view fills its
  /// panel.
  bool same_scale = true;
  double margin = 0.06;  ///< fraction of each panel left empty around the fitted scene
  /// Fit the projection to these corners instead of the scene geometry.
  std::optional<Eigen::AlignedBox3d> fit_box;
  int supersample = 2;  ///< samples per pixel along x and y (1: no antialiasing)
  Eigen::Vector3d background = Eigen::Vector3d(1, 1, 1);
  bool transparent_background = false;  ///< background alpha 0 (PNG with alpha)
  bool view_titles = false;             ///< write each view's name in its panel's top-left corner
  Eigen::Vector3d title_color = Eigen::Vector3d(0.45, 0.45, 0.45);
  // Lighting (a directional light near the camera, slightly up-left).
  double ambient = 0.32;
  double diffuse = 0.68;
  double specular = 0.18;
  double shininess = 40.0;
};

/// Renders every view of the scene into one options.width x options.height image.
/// Throws std::invalid_argument for inconsistent scene arrays (index out of range, colour
/// arrays of the wrong size) or a non-positive size.
Image render_views(const RenderScene& scene, const RenderOptions& options);

/// Renders one view into a width x height image (the layout and titles of render_views are not
/// applied; fitting, lighting and supersampling are).
Image render_view(const RenderScene& scene, const View& view, int width, int height,
                  const RenderOptions& options);

/// Pixel width of `text` drawn with draw_text at `scale` (6 * scale per character, minus the
/// trailing gap); the height is 7 * scale.
int text_width(const std::string& text, int scale);
/// Draws `text` with its top-left corner at (x, y), clipped to the image, optionally with a
/// one-pixel halo.
void draw_text(Image& image, int x, int y, const std::string& text, const Eigen::Vector3d& color,
               int scale = 2, const std::optional<Eigen::Vector3d>& halo = std::nullopt);

/// Copies `src` into `dst` with its top-left corner at (x, y), clipped.
void blit(Image& dst, const Image& src, int x, int y);
/// Lays images out in a grid (row-major, `columns` per row, 0: one row) with `padding` pixels
/// between and around them, cells as large as the largest image, images centred in their cell.
Image compose_grid(const std::vector<Image>& images, int columns = 0, int padding = 0,
                   const Eigen::Vector3d& background = Eigen::Vector3d::Ones());

/// PNG bytes (RGB when every pixel is opaque, else RGBA). Deterministic.
std::string encode_png(const Image& image);
/// Writes the PNG atomically (temporary file + rename). Throws std::runtime_error on failure.
void write_png(const std::string& path, const Image& image);

}  // namespace xparam
