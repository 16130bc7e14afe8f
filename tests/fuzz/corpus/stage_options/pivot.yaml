sim:
  pivot_um: [0, 0, 1500]
  seed: 7
  resolution_urad: 1
  repeatability_um: 0.005
