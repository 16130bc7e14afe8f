// semvs-servo-visp-peer: times ViSP 3.5's photometric servo on images the
// `semvs bench servo` command writes, so that the GPL library is linked into
// this separate comparison executable only (never into semvs or its cores).
//
// Usage: semvs-servo-visp-peer DESIRED.pgm CURRENT.pgm [CURRENT.pgm ...]
//        --focal-px F --depth-m Z --iterations N --border B
// Prints one JSON line: {"visp_servo_ms": .., "visp_lm_ms": .., "iterations": ..}
//  - visp_servo_ms: vpFeatureLuminance::buildFrom + vpServo::computeControlLaw
//    (eye-in-hand camera, interaction matrix at the desired feature,
//    pseudo-inverse), 6 DoF, the documented ViSP way;
//  - visp_lm_ms: buildFrom + error + the LM-like law with the desired
//    interaction matrix and Hessian precomputed (as ViSP's photometric example).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpImage.h>
#include <visp3/visual_features/vpFeatureLuminance.h>
#include <visp3/vs/vpServo.h>

namespace {

vpImage<unsigned char> Load(const std::string& path) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) {
    std::fprintf(stderr, "semvs-servo-visp-peer: cannot read '%s'\n", path.c_str());
    std::exit(2);
  }
  vpImage<unsigned char> I(static_cast<unsigned>(m.rows), static_cast<unsigned>(m.cols));
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) I[r][c] = m.at<uint8_t>(r, c);
  return I;
}

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> images;
  double focal_px = 0, depth_m = 0;
  int iterations = 20;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--focal-px" && i + 1 < argc) focal_px = std::atof(argv[++i]);
    else if (a == "--depth-m" && i + 1 < argc) depth_m = std::atof(argv[++i]);
    else if (a == "--iterations" && i + 1 < argc) iterations = std::atoi(argv[++i]);
    else if (a == "--help" || a == "-h") {
      std::printf("usage: semvs-servo-visp-peer DESIRED.pgm CURRENT.pgm... --focal-px F --depth-m Z --iterations N\n");
      return 0;
    } else images.push_back(a);
  }
  if (images.size() < 2 || focal_px <= 0 || depth_m <= 0 || iterations < 1) {
    std::fprintf(stderr, "semvs-servo-visp-peer: need DESIRED CURRENT... --focal-px F>0 --depth-m Z>0\n");
    return 2;
  }
  const vpImage<unsigned char> Id = Load(images[0]);
  std::vector<vpImage<unsigned char>> currents;
  for (size_t i = 1; i < images.size(); ++i) currents.push_back(Load(images[i]));
  const unsigned h = Id.getHeight(), w = Id.getWidth();
  vpCameraParameters cam;
  cam.initPersProjWithoutDistortion(focal_px, focal_px, 0.5 * (w - 1), 0.5 * (h - 1));

  vpFeatureLuminance sId;
  sId.init(h, w, depth_m);
  sId.setCameraParameters(cam);
  vpImage<unsigned char> Idc = Id;
  sId.buildFrom(Idc);
  vpFeatureLuminance sI;
  sI.init(h, w, depth_m);
  sI.setCameraParameters(cam);
  vpImage<unsigned char> Ic = currents[0];
  sI.buildFrom(Ic);

  // (1) vpServo, interaction matrix at the desired feature.
  vpServo task;
  task.setServo(vpServo::EYEINHAND_CAMERA);
  task.addFeature(sI, sId);
  task.setLambda(0.5);
  task.setInteractionMatrixType(vpServo::DESIRED, vpServo::PSEUDO_INVERSE);
  task.computeControlLaw();  // warm-up: the desired interaction matrix
  double servo_ms = 0;
  for (int it = 0; it < iterations; ++it) {
    vpImage<unsigned char> I = currents[size_t(it) % currents.size()];
    const auto t0 = std::chrono::steady_clock::now();
    sI.buildFrom(I);
    const vpColVector v = task.computeControlLaw();
    servo_ms += Ms(t0, std::chrono::steady_clock::now());
    if (v.size() != 6) return 3;
  }

  // (2) The LM-like law with the desired matrix precomputed.
  vpMatrix Lsd;
  sId.interaction(Lsd);
  const vpMatrix Hsd = Lsd.AtA();
  vpMatrix diagHsd(6, 6);
  diagHsd.eye();
  for (unsigned i = 0; i < 6; ++i) diagHsd[i][i] = Hsd[i][i];
  const vpMatrix Hinv = (Hsd + 1e-3 * diagHsd).inverseByLU();
  const vpMatrix HLt = Hinv * Lsd.t();
  vpColVector e;
  double lm_ms = 0;
  for (int it = 0; it < iterations; ++it) {
    vpImage<unsigned char> I = currents[size_t(it) % currents.size()];
    const auto t0 = std::chrono::steady_clock::now();
    sI.buildFrom(I);
    sI.error(sId, e);
    const vpColVector v = -0.5 * (HLt * e);
    lm_ms += Ms(t0, std::chrono::steady_clock::now());
    if (v.size() != 6) return 3;
  }
  std::printf("{\"visp_servo_ms\": %.6f, \"visp_lm_ms\": %.6f, \"iterations\": %d, \"width\": %u, \"height\": %u}\n",
              servo_ms / iterations, lm_ms / iterations, iterations, w, h);
  return 0;
}
