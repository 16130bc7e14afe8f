#pragma once
// Template tracking by inverse-compositional Gauss-Newton (thesis §7.2,
// eq. 7.1-7.6; Baker & Matthews' inverse-compositional form), with
//  - SSD (eq. 7.1), ZNCC (gain/offset invariant) and the defocus-aware
//    method of §7.2.3 (eq. 7.11-7.18), where the in-focus template is blurred
//    artificially (eq. 7.14-7.15) and the blur level sigma is estimated with
//    the warp;
//  - a Gaussian pyramid for large motion, constant-velocity prediction;
//  - lost-track detection (quality, visibility, divergence) and re-acquisition
//    by a ZNCC template search over the whole frame.
//
// Everything that depends on the template alone (blurred templates, steepest
// descent images, Hessians) is precomputed once in BuildTemplate; the
// per-frame step reuses the buffers of a Workspace and does not allocate
// (after the first frame of a given size).
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"
#include "semvs/tracker/warp.h"

namespace semvs::tracker {

enum class Method { kSsd, kZncc, kDefocus };
const char* ToString(Method method);
Result<Method> ParseMethod(const std::string& text);  // ssd | zncc | defocus

// How the defocus-aware tracker updates sigma.
enum class SigmaUpdate {
  kJointIntensity,    // Gauss-Newton on (u, sigma) jointly, intensity residual of eq. 7.11
  kGradientMatching,  // the thesis's alternation: sigma from the gradient G (eq. 7.12, 7.18)
};

struct TrackerOptions {
  Method method = Method::kSsd;
  WarpKind warp = WarpKind::kRigid;
  int pyramid_levels = 3;          // 1 = no pyramid
  int max_iterations = 30;         // per pyramid level
  double convergence_px = 0.005;   // stop when the update moves no corner more than this
                                   // (full resolution; coarse levels 0.05 level px), or after
                                   // 2 steps lowering the cost < 1e-4: lowest-cost estimate kept
  bool predict_motion = true;      // constant-velocity prediction of the warp
  // Defocus-aware tracker: sigma grid of the precomputed blurred templates.
  double sigma_max_px = 6.0;
  double sigma_step_px = 0.25;
  SigmaUpdate sigma_update = SigmaUpdate::kJointIntensity;
  // Lost-track detection.
  double min_quality = 0.35;            // ZNCC of the warped image vs (blurred) template
  double min_visible_fraction = 0.85;   // of the template pixels inside the frame
  double max_scale_change = 0.5;        // |log scale| beyond this is divergence
  // Re-acquisition by a ZNCC template search.
  bool reacquire = true;
  double reacquire_min_zncc = 0.5;
  int reacquire_level = 1;              // pyramid level of the search (0 = full resolution)

  bool IsValid(std::string* why) const;
};

enum class TrackStatus { kOk, kLost };

// What the tracker carries from one frame to the next.
struct TrackState {
  Warp warp;                 // template coords (centred) -> image px
  Warp velocity;             // warp increment of the last frame (prediction)
  double sigma_px = 0;       // estimated blur of the current image (defocus method)
  TrackStatus status = TrackStatus::kOk;
  int frames_since_ok = 0;
};

struct TrackResult {
  TrackState state;
  double quality = -1;           // ZNCC in [-1, 1] of the warped image vs the model
  // Blur of the image (defocus method), corrected for the blur added by the
  // bilinear resampling; state.sigma_px is the uncorrected model blur.
  double sigma_px = 0;
  double visible_fraction = 0;
  double gradient_g = 0;         // eq. 7.13 on the warped image (mean per pixel)
  int iterations = 0;            // Gauss-Newton iterations, all levels
  bool converged = false;
  bool reacquired = false;       // this frame recovered a lost track
  std::string why_lost;          // empty when ok
};

// The precomputed template (immutable). Built from a reference image and ROI.
class Template {
 public:
  struct Level;  // per pyramid level (defined in the .cpp)
  ~Template();
  Template(Template&&) noexcept;
  Template& operator=(Template&&) noexcept;

  const TrackerOptions& options() const { return options_; }
  cv::Rect roi() const { return roi_; }
  // Centre of the template in template-pixel coordinates ((w-1)/2, (h-1)/2):
  // template point x (warp input) = pixel - centre.
  Eigen::Vector2d centre_px() const { return centre_px_; }
  // The identity-pose state: the warp puts the template back where it was cut.
  TrackState InitialState() const;
  // Sigma grid (defocus method) or {0}.
  const std::vector<double>& sigma_grid_px() const { return sigma_grid_px_; }
  // Gradient G (eq. 7.13, mean per pixel) of the template blurred by sigma.
  double TemplateGradient(double sigma_px) const;
  // Reference pixels, blurred by sigma (grid-interpolated), as CV_32F w x h.
  cv::Mat BlurredTemplate(double sigma_px) const;

 private:
  friend Result<Template> BuildTemplate(const cv::Mat&, const cv::Rect&, const TrackerOptions&);
  friend class Tracker;
  Template();
  TrackerOptions options_;
  cv::Rect roi_;
  Eigen::Vector2d centre_px_;
  std::vector<double> sigma_grid_px_;
  std::vector<std::unique_ptr<Level>> levels_;
  cv::Mat reference_region_f32_;   // ROI plus a margin, level 0, unblurred
  int margin_px_ = 0;
};

// Checks the options and the ROI (inside the image, at least 16x16 px, with
// texture: refuses a flat template whose Hessian is singular).
Result<Template> BuildTemplate(const cv::Mat& reference, const cv::Rect& roi,
                               const TrackerOptions& options);

// The per-frame step. Holds the template and reusable buffers only: the
// track state is explicit, Step(image, state) -> result.
class Tracker {
 public:
  explicit Tracker(std::shared_ptr<const Template> tmpl);
  ~Tracker();
  Tracker(Tracker&&) noexcept;

  // image: CV_8UC1, CV_16UC1 or CV_32FC1. Throws InputError on other types.
  TrackResult Step(const cv::Mat& image, const TrackState& state);
  const Template& tmpl() const { return *tmpl_; }
  // The current image sampled on the template grid at the last warp of the
  // last Step (CV_32F, template size): the tracked zone, aligned with the
  // template. A view of an internal buffer, valid until the next Step.
  cv::Mat WarpedPatch() const;

 private:
  struct Workspace;
  struct Refinement {
    int iterations = 0;
    bool converged = false;
    double quality = -1;
    double visible = 0;
    double gradient = 0;
    double interp_var_px2 = 0;
  };
  // Coarse-to-fine Gauss-Newton from *warp, *sigma (updated in place).
  Refinement Refine(Warp* warp, double* sigma);
  // Gauss-Newton on pyramid level L (warp in level units); true when it
  // converged (step below tolerance, or the cost stopped decreasing: then
  // the lowest-cost estimate is kept). Adds its iterations to *iterations.
  bool RefineLevel(int L, Warp* warp, double* sigma, int* iterations);
  // Converts and pyramids the frame of this Step around the template under
  // *around (a region of it), or all of it (around == nullptr).
  void BuildPyramid(const Warp* around);
  // Quality, visibility, gradient and resampling blur at the final estimate.
  void Assess(const Warp& warp, double sigma, Refinement* run);
  // ZNCC template search over the whole frame; false with a reason if none.
  bool Search(const Warp& last, double sigma, Warp* found, std::string* why);
  // Empty when the refinement is a valid track, else why it is lost.
  std::string Judge(const Refinement& run, const Warp& warp, double sigma) const;
  std::shared_ptr<const Template> tmpl_;
  std::unique_ptr<Workspace> ws_;
};

// ZNCC of two equally sized float vectors (helper, also for tests).
double Zncc(const float* a, const float* b, int n);

}  // namespace semvs::tracker
