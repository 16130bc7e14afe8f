sample: {kind: gold_on_carbon, size_um: 50, texel_um: 0.2, particles: 200, min_radius_um: 0.1, max_radius_um: 0.8, seed: 9}
physics: {brightness_wander: true, wander_gain: 0.1, wander_period_s: 3, step_interval_s: 2, step_size: 0.05}
