#pragma once
// Single-image noise level: the standard deviation σn (grey levels) of the
// additive white noise on an image, robust to real texture.
//
// Method (Immerkær's Laplacian-difference operator with block minimum
// statistics; ours):
//   r(x, y) = (I ∗ N)(x, y),  N = [1 −2 1; −2 4 −2; 1 −2 1]
// responds to white noise of variance σn² with E[r²] = 36 σn² (Σ N² = 36) and
// to smooth texture hardly at all, but to fine, sharp texture strongly: the
// whole-image mean (Immerkær 1996) takes real texture for noise (18 grey
// levels measured on a sharp natural image with σn = 2). Here the image is cut
// into blocks of block_px × block_px; each block's v_b = mean r² over it is
// 36 σn² plus that block's texture energy (≥ 0). Texture only adds, so the
// flattest blocks carry the noise: σn² = v_(q) / (36 c_q), with v_(q) the
// q-quantile of the v_b and c_q the q-quantile of v_b / (36 σn²) for noise
// alone — a χ²_k / k law with k = n_b / 3.78 effective degrees of freedom
// (neighbouring r share taps: Σ_lags ρ² = (1 + 2·(2/3)² + 2·(1/6)²)² = 3.78),
// taken by the Wilson–Hilferty approximation. That start is refined (a few
// fixed-point iterations) into the mean of v_b over every block consistent
// with noise alone (v_b ≤ 36 σn² times the 99th percentile of χ²_k/k),
// divided by the mean of χ²_k/k truncated there: on a noise-dominated image
// the whole-image mean (as precise as Immerkær's), on a textured one the
// flat blocks only. Blocks with more than
// max_saturated_fraction of their pixels at the type's limits (0 or 255 for
// mono8, 0 or 65535 for mono16) are skipped: clipping hides noise.
//
// Defaults (32-px blocks, 2 % quantile): larger blocks make each block's χ²
// tighter, so fewer textured blocks pass as noise-consistent in the refinement
// (on real textures at focus: solvay +21 % → +9 %, aero3 +13 % → +6 % against
// 16-px blocks at 5 %); unbiased on pure noise down to 32 × 32 images (the
// block shrinks to fit min_blocks). 0.6 ms CPU per 512 × 512 frame (docs/dfd.md).
//
// Contract: needs flat-enough blocks to exist (q of them): an image textured at
// the pixel scale everywhere (no block with texture energy ≪ noise) is
// over-estimated; signal-dependent (shot) noise is estimated at the level of
// the flattest blocks. Accuracy measured on real textures: docs/dfd.md.
//
//   auto s = EstimateNoiseLevelRobust(image);      // image: mono8/mono16/CV_32F
//   if (s.ok()) use(s->sigma);
#include <string>

#include <opencv2/core.hpp>

#include "semvs/common/status.h"

namespace semvs {

struct RobustNoiseOptions {
  int block_px = 32;                     // block side (residual pixels); shrinks to fit small images
  double quantile = 0.02;                // which flattest fraction of the blocks carries the noise
  double max_saturated_fraction = 0.05;  // blocks with more pixels at the type's limits are skipped
  int min_blocks = 8;                    // fewer usable blocks → InvalidInput
  int refine_iterations = 3;             // mean over the noise-consistent blocks (0: quantile only)

  bool IsValid(std::string* why) const;
};

struct RobustNoiseEstimate {
  double sigma = 0;        // σn, grey levels
  int block_px = 0;        // block side used
  int blocks_used = 0;     // blocks ranked (not saturated)
  int blocks_total = 0;
};

// σn of `image` (one channel, 2-D, mono8/mono16/CV_32F). InvalidInput on an
// empty, multi-channel or too small image (fewer than min_blocks blocks of at
// least 4 × 4 residual pixels) or when too few blocks are unsaturated.
Result<RobustNoiseEstimate> EstimateNoiseLevelRobust(const cv::Mat& image,
                                                     const RobustNoiseOptions& options = {});

// The same, σn only, for callers that have checked the image already. An
// image too small for min_blocks blocks uses as many as fit (down to one: the
// whole interior, i.e. Immerkær's estimate in r² form); 0 when even that fails
// (smaller than 6 × 6, or saturated).
double RobustNoiseSigma(const cv::Mat& image, const RobustNoiseOptions& options = {});

}  // namespace semvs
