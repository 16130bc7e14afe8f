#pragma once
// Simulated samples: a physical size, a height map h(x_o, y_o) and a texture
// (secondary-electron yield factor) a(x_o, y_o) in [0, 1], both in the sample
// (plate) frame F_o, micrometres, origin at the centre of the sample.
//
// A sample is immutable once built (thread-safe to render from several
// threads). Raster samples keep a mip pyramid of the texture so the renderer
// can box-filter it over a pixel's footprint (anti-aliasing); the chessboard
// rig is analytic (exact box filter of a square wave), so it stays sharp and
// alias-free from 300x to 10000x.
#include <cstdint>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

namespace semvs::sim {

// One chessboard field of the multi-scale rig (thesis Fig. 2.5).
struct RigField {
  double square_um = 0;
  int squares_x = 0, squares_y = 0;  // squares per row / column (inner corners = n - 1)
  double centre_x_um = 0, centre_y_um = 0;  // field centre in the plate frame
};

class Sample {
 public:
  // Surface at (x, y): height (um), its slopes dh/dx, dh/dy and its
  // Laplacian (1/um; negative on convex edges and ridges).
  struct Surface {
    float height_um = 0, dhdx = 0, dhdy = 0, laplacian_per_um = 0;
  };

  // Builds from rasters: `albedo` CV_32F in [0, 1] and `height_um` CV_32F
  // (possibly of a different resolution), covering [-size/2, size/2]^2.
  // Outside the raster the texture is `background_albedo` and the height 0.
  static std::shared_ptr<const Sample> FromRasters(std::string kind, double size_x_um,
                                                   double size_y_um, const cv::Mat& albedo,
                                                   const cv::Mat& height_um,
                                                   float background_albedo);
  // The analytic multi-scale rig; `fields` are the chessboards.
  static std::shared_ptr<const Sample> ChessboardRig(std::vector<RigField> fields,
                                                     float dark_albedo, float light_albedo);

  const std::string& kind() const { return kind_; }
  double size_x_um() const { return size_x_um_; }
  double size_y_um() const { return size_y_um_; }
  double texel_um() const { return texel_um_; }     // finest texture detail (0: analytic)
  bool flat() const { return flat_; }               // height is 0 everywhere
  const std::vector<RigField>& rig_fields() const { return rig_fields_; }

  // Texture averaged over a square footprint of side `footprint_um` centred at (x, y).
  float Albedo(float x_um, float y_um, float footprint_um) const;
  Surface SurfaceAt(float x_um, float y_um) const;
  float HeightUm(float x_um, float y_um) const { return SurfaceAt(x_um, y_um).height_um; }

 private:
  Sample() = default;
  float RasterAlbedo(float x_um, float y_um, float footprint_um) const;
  float RigAlbedo(float x_um, float y_um, float footprint_um) const;

  std::string kind_;
  double size_x_um_ = 0, size_y_um_ = 0;
  double texel_um_ = 0;
  bool flat_ = true;
  float background_albedo_ = 0;
  std::vector<cv::Mat> albedo_mips_;  // CV_32F, level l has texel 2^l * texel_um_
  cv::Mat surface_;                   // CV_32FC3 (h, dh/dx, dh/dy) on its own grid
  double surface_texel_um_ = 1;
  std::vector<RigField> rig_fields_;
  float dark_ = 0.15f, light_ = 0.85f;
};

// Bilinear lookup of the packed surface raster (inline: the renderer's hot loop).
inline Sample::Surface Sample::SurfaceAt(float x_um, float y_um) const {
  if (flat_) return {};
  const cv::Mat& m = surface_;
  const float fx = (x_um + 0.5f * static_cast<float>(size_x_um_)) / static_cast<float>(surface_texel_um_) - 0.5f;
  const float fy = (y_um + 0.5f * static_cast<float>(size_y_um_)) / static_cast<float>(surface_texel_um_) - 0.5f;
  const int x0 = static_cast<int>(std::floor(fx));
  const int y0 = static_cast<int>(std::floor(fy));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return {};
  const float ax = fx - x0, ay = fy - y0;
  const cv::Vec4f* r0 = m.ptr<cv::Vec4f>(y0) + x0;
  const cv::Vec4f* r1 = m.ptr<cv::Vec4f>(y0 + 1) + x0;
  const float w00 = (1 - ax) * (1 - ay), w01 = ax * (1 - ay), w10 = (1 - ax) * ay, w11 = ax * ay;
  Surface s;
  s.height_um = w00 * r0[0][0] + w01 * r0[1][0] + w10 * r1[0][0] + w11 * r1[1][0];
  s.dhdx = w00 * r0[0][1] + w01 * r0[1][1] + w10 * r1[0][1] + w11 * r1[1][1];
  s.dhdy = w00 * r0[0][2] + w01 * r0[1][2] + w10 * r1[0][2] + w11 * r1[1][2];
  s.laplacian_per_um = w00 * r0[0][3] + w01 * r0[1][3] + w10 * r1[0][3] + w11 * r1[1][3];
  return s;
}

// ---- Procedural samples (seeded: the same parameters give the same sample) ----

struct MembraneOptions {
  double size_um = 600;         // square side
  double texel_um = 0.25;       // texture raster resolution
  double relief_um = 6;         // amplitude of the slow bulges (tilt observability)
  double wrinkle_height_um = 1.2;  // ridges with steep flanks (SE edge contrast)
  int wrinkles = 250;
  double texture_contrast = 0.35;  // std of the albedo texture around its mean
  int debris = 900;             // small bright particles / dark pits (a few px at 1000x)
  uint64_t seed = 7;
  bool IsValid(std::string* why) const;
};
std::shared_ptr<const Sample> MakeMembrane(const MembraneOptions& options);

struct RigOptions {
  // Square sizes of the fields (Fig. 2.5); each field has squares_x x squares_y
  // squares and sits in a white margin one square wide.
  std::vector<double> squares_um = {25, 10, 5, 2, 1};
  int squares_x = 9, squares_y = 7;     // 8 x 6 inner corners
  double centre_square_um = 25;         // this field is centred at the plate origin
  float dark_albedo = 0.15f, light_albedo = 0.85f;
  bool IsValid(std::string* why) const;
};
std::shared_ptr<const Sample> MakeChessboardRig(const RigOptions& options);

struct MemsOptions {
  double size_um = 400;
  double texel_um = 0.25;
  double structure_height_um = 20;  // comb fingers / proof mass above the substrate
  double finger_width_um = 4, finger_gap_um = 4, finger_length_um = 60;
  uint64_t seed = 11;
  bool IsValid(std::string* why) const;
};
std::shared_ptr<const Sample> MakeMems(const MemsOptions& options);

struct ParticlesOptions {  // gold-on-carbon, after Cizmar's ARTIMAGEN
  double size_um = 40;
  double texel_um = 0.02;
  int particles = 2500;
  double min_radius_um = 0.03, max_radius_um = 0.4;
  uint64_t seed = 13;
  bool IsValid(std::string* why) const;
};
std::shared_ptr<const Sample> MakeGoldOnCarbon(const ParticlesOptions& options);

// A real texture: the albedo from an image file (PNG/TIFF/JPEG/PGM, 8- or
// 16-bit, colour converted to grey; grey level / full scale = albedo), the
// file `width_um` wide on the sample (texel = width_um / columns), centred on
// the plate origin, shown upright in the rendered image at stage pose 0 (file
// row 0 at the image top, column 0 at the left). Optional relief: a height map
// from a second file (or the albedo's own grey levels), full scale =
// `height_range_um`, smoothed by a Gaussian of `height_smoothing_texels`.
// YAML (scenario `sample`): kind: image, path, width_um, and optionally
// height_path, height_range_um (or height_per_grey_um), height_smoothing_texels,
// background_albedo. A missing or unreadable file is an InputError naming it.
struct ImageSampleOptions {
  std::string albedo_path;
  double width_um = 0;
  std::string height_path;             // empty: the albedo's grey levels (when height_range_um != 0)
  double height_range_um = 0;          // 0: flat
  double height_smoothing_texels = 1.0;
  double background_albedo = 0.2;      // outside the image
  bool IsValid(std::string* why) const;
};
std::shared_ptr<const Sample> MakeFromImageFiles(const ImageSampleOptions& options);
// Shorthand: height from the albedo's grey level, `height_per_grey_um` per grey level (0 = flat).
std::shared_ptr<const Sample> MakeFromImageFile(const std::string& path, double width_um,
                                                double height_per_grey_um = 0);
// Uniform albedo, flat: texture-less (0.5) or saturated (1.0) negative scenes.
std::shared_ptr<const Sample> MakeUniform(std::string kind, double size_um, float albedo);

// Builds a sample from its scenario YAML node (`kind:` plus that kind's
// options); throws InputError on unknown kinds/keys or invalid values.
// Samples are cached by their YAML text: loading a scenario twice is cheap.
std::shared_ptr<const Sample> MakeSampleFromYaml(const YAML::Node& node);

}  // namespace semvs::sim
