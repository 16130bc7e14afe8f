pyramid_levels: 3
min_quality: 0.35
tilt_prior_std_deg: 3
nominal_wd_mm: 10
use_dfd_depth: true
