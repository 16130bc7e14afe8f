// blur[]: known-blur stacks of real textures through what `semvs focus-curve
// --images` runs (the sharpest frame by G as the Fourier reference, the
// gradient feature's noise level), against the known σ and σn.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "real_bench.h"
#include "semvs/common/check.h"
#include "semvs/dfd/fourier_blur.h"
#include "semvs/dfd/gradient.h"

namespace semvs::bench_real {

std::string OpencvDataDir() { return "/usr/share/doc/opencv-doc/examples/data"; }
std::string VispImagesDir() { return "/usr/share/visp-images-data/ViSP-images"; }

bool RealOptions::IsValid(std::string* why) const { return true; }

cv::Mat LoadGrey(const std::string& path) {
  SEMVS_THROW_UNLESS(std::filesystem::exists(path),
                     "'" << path << "' not found: install the Debian packages opencv-doc and visp-images-data");
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  SEMVS_THROW_UNLESS(!m.empty(), "cannot read '" << path << "' as an image");
  return m;
}

BlurStack MakeBlurStack(const cv::Mat& texture_grey, const std::vector<double>& sigma_px, double noise_sigma,
                        uint64_t seed) {
  SEMVS_THROW_UNLESS(!texture_grey.empty() && texture_grey.channels() == 1, "blur stack: a grey texture is needed");
  SEMVS_THROW_UNLESS(noise_sigma >= 0, "blur stack: noise sigma must be >= 0");
  cv::Mat t;
  texture_grey.convertTo(t, CV_32F, 215.0 / 255.0, 20.0);
  BlurStack s;
  s.sigma_px = sigma_px;
  s.noise_sigma = noise_sigma;
  s.noise_truth = std::sqrt(noise_sigma * noise_sigma + 1.0 / 12.0);
  cv::RNG rng(seed);
  for (double sigma : sigma_px) {
    SEMVS_THROW_UNLESS(sigma >= 0, "blur stack: sigma must be >= 0");
    cv::Mat b = t.clone();
    if (sigma > 0) cv::GaussianBlur(t, b, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
    cv::Mat n(b.size(), CV_32F);
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise_sigma);
    cv::Mat out;
    cv::Mat(b + n).convertTo(out, CV_8U);  // rounds and saturates like an ADC
    s.frames.push_back(out);
  }
  return s;
}

namespace {

// The whole-image Immerkær estimate the dfd core used before (for comparison).
double WholeImageImmerkaer(const cv::Mat& image) {
  cv::Mat f;
  image.convertTo(f, CV_32F);
  double sum = 0;
  for (int y = 1; y + 1 < f.rows; ++y) {
    const float* a = f.ptr<float>(y - 1);
    const float* b = f.ptr<float>(y);
    const float* c = f.ptr<float>(y + 1);
    for (int x = 1; x + 1 < f.cols; ++x)
      sum += std::abs((a[x - 1] + a[x + 1] + c[x - 1] + c[x + 1]) - 2.0 * (a[x] + c[x] + b[x - 1] + b[x + 1]) +
                      4.0 * b[x]);
  }
  return std::sqrt(M_PI / 2.0) * sum / (6.0 * (f.cols - 2) * (f.rows - 2));
}

struct Texture {
  std::string name, path;
};

std::vector<Texture> Textures(bool smoke) {
  const std::string cv = OpencvDataDir(), vp = VispImagesDir();
  std::vector<Texture> t{{"fruits", cv + "/fruits.jpg"},
                         {"building", cv + "/building.jpg"},
                         {"home", cv + "/home.jpg"},
                         {"aero3", cv + "/aero3.jpg"},
                         {"solvay", vp + "/Solvay/Solvay_conference_1927_Version2_640x440.png"},
                         {"baboon", cv + "/baboon.jpg"},
                         {"klimt", vp + "/Klimt/Klimt.png"}};
  if (smoke) t.resize(1);
  return t;
}

nlohmann::json RunOneStack(const Texture& tex, const std::vector<double>& sigmas, double noise_sigma) {
  const BlurStack st = MakeBlurStack(LoadGrey(tex.path), sigmas, noise_sigma, 7);
  dfd::GradientOptions go;
  go.refuse_textureless = false;
  size_t best = 0;
  double best_g = -1;
  std::vector<double> noise, noise_old;
  for (size_t i = 0; i < st.frames.size(); ++i) {
    auto g = dfd::ComputeGradientFeature(st.frames[i], {}, go);
    SEMVS_THROW_UNLESS(g.ok(), tex.name << ": " << g.status().ToString());
    if (g->g > best_g) best_g = g->g, best = i;
    noise.push_back(g->noise_level);
    noise_old.push_back(WholeImageImmerkaer(st.frames[i]));
  }
  auto ref = dfd::FourierReference::Create(st.frames[best], {});
  SEMVS_THROW_UNLESS(ref.ok(), tex.name << ": Fourier reference: " << ref.status().ToString());
  // Diagnostic: the Fourier σ with σn given (the truth), not estimated.
  dfd::FourierBlurOptions known;
  known.noise_level = st.noise_truth;
  auto ref_known = dfd::FourierReference::Create(st.frames[best], {}, known);
  SEMVS_THROW_UNLESS(ref_known.ok(), tex.name << ": Fourier reference: " << ref_known.status().ToString());
  double sigma_err_known = 0;
  nlohmann::json frames = nlohmann::json::array();
  double sigma_err = 0, noise_err = 0, noise_err_old = 0;
  int refused = 0;
  for (size_t i = 0; i < st.frames.size(); ++i) {
    auto b = dfd::EstimateBlur(*ref, st.frames[i]);
    const double rel = noise[i] / st.noise_truth - 1, rel_old = noise_old[i] / st.noise_truth - 1;
    noise_err = std::max(noise_err, std::abs(rel));
    noise_err_old = std::max(noise_err_old, std::abs(rel_old));
    nlohmann::json f{{"sigma_true_px", sigmas[i]}, {"noise", noise[i]}, {"noise_whole_image_immerkaer", noise_old[i]}};
    if (auto bk = dfd::EstimateBlur(*ref_known, st.frames[i]); bk.ok() && sigmas[i] >= 0.5 - 1e-9)
      sigma_err_known = std::max(sigma_err_known, std::abs(bk->sigma_px - sigmas[i]));
    if (b.ok()) {
      f["sigma_px"] = b->sigma_px;
      if (sigmas[i] >= 0.5 - 1e-9) sigma_err = std::max(sigma_err, std::abs(b->sigma_px - sigmas[i]));
    } else {
      f["sigma_px"] = nullptr;
      f["sigma_status"] = b.status().ToString();
      if (sigmas[i] >= 0.5 - 1e-9) ++refused;
    }
    frames.push_back(f);
  }
  const cv::Mat& f0 = st.frames.front();
  return {{"texture", tex.name},
          {"file", tex.path},
          {"size", {f0.cols, f0.rows}},
          {"noise_sigma_added", noise_sigma},
          {"noise_truth", st.noise_truth},
          {"sigma_max_abs_err_px", sigma_err},
          {"sigma_refused_frames", refused},
          {"sigma_max_abs_err_px_noise_given", sigma_err_known},
          {"noise_max_rel_err", noise_err},
          {"noise_max_rel_err_whole_image_immerkaer", noise_err_old},
          {"reference_frame", best},
          {"frames", frames}};
}

}  // namespace

nlohmann::json RunBlurCases(const RealOptions& options) {
  std::vector<double> sigmas;
  if (options.smoke) {
    sigmas = {0, 1, 3};
  } else {
    for (int i = 0; i <= 10; ++i) sigmas.push_back(0.5 * i);
  }
  nlohmann::json out = nlohmann::json::array();
  for (const Texture& t : Textures(options.smoke)) out.push_back(RunOneStack(t, sigmas, 2.0));
  return out;
}

}  // namespace semvs::bench_real
