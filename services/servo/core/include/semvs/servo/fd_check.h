#pragma once
// The interaction matrix against finite differences of the simulator
// (PHYSICS.md, "Tests that tie algorithm to physics"): move the simulated
// stage by ±delta in one DoF, render noise-free, and compare the central
// difference (I+ − I−) / 2 delta of the pre-filtered images with the column
// of L_I for that DoF. Shared by the servo's simulator tests and `semvs bench
// servo` (`jacobian_fd_agreement`). Target semvs_servo_sim.
//
// Why supersampling: the renderer point-samples a (mip-mapped) texture once
// per pixel, so content above the pixel Nyquist aliases; a sub-pixel motion
// then changes the aliased pattern differently from what the image gradient
// predicts (measured at 256 px: a 0.1 px translation agrees only to 17 %, a
// 0.7 px one to 6 %). Tilt moves a 60x perspective image by ~0.1 px at the
// corners, so the tilt columns could not be checked at all (56-66 %). With
// `supersample` > 1 each frame is rendered at that many times the resolution
// over the same field, Gaussian-filtered (sigma = antialias_px output pixels,
// the pixel's point-spread) and area-averaged: a pixel that integrates its
// area, as a scanned beam with a finite probe does.
#include <array>
#include <vector>

#include "semvs/common/status.h"
#include "semvs/imaging/sim.h"
#include "semvs/servo/photometric.h"

namespace semvs::servo {

struct FdCheckOptions {
  int size_px = 256;            // output frame (square)
  int supersample = 4;          // render factor (1: the plain point-sampled render)
  double antialias_px = 0.8;    // Gaussian before decimation (output px), supersample > 1
  bool use_depth = true;        // desired depth map to the model (relief)
  // Steps per DoF (x, y, z in um; rx, ry, rz in rad); 0 = the default:
  // 0.7 px in x, y; 1/20 of the depth of field in z; 2 deg of tilt (a
  // larger tilt foreshortens the image by 1 - cos, which the central
  // difference does not cancel: 8 deg shifts the border by 1.2 px); 0.7 px
  // at the image edge in rz.
  std::array<double, 6> delta{};
  bool IsValid(std::string* why) const;
};

struct FdColumn {
  int dof = 0;                  // 0..5 = x, y, z, rx, ry, rz (stage frame)
  double delta = 0;             // the step used
  double relative_error = 0;    // ||fd − L|| / ||fd||
  double agreement = 0;         // 1 − relative_error
  double fd_norm = 0, model_norm = 0;
};

// Checks the columns `dofs` for `scenario` (its projection decides the
// model; edge_tilt_contrast as set: the SE yield's tilt dependence breaks
// luminance constancy, eq. 5.5).
Result<std::vector<FdColumn>> CheckInteractionMatrix(const sim::Scenario& scenario, const std::vector<int>& dofs,
                                                     const FdCheckOptions& options);

}  // namespace semvs::servo
