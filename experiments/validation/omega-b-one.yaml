# Issue 6 timing: omega_b of ONE configuration by the buckling_time protocol to +-0.5 % (95 %),
# from a coarse range, with the automatic omega choice. The representative rod at
# D_bar = 0.273 (Sec. IV), the same physics and protocol as that point of experiments/fig7.yaml.
#   /usr/bin/time helix run experiments/validation/omega-b-one.yaml --workers 2
#   helix report --figure S5 --experiment omega-b-one
name: omega-b-one
description: omega_b of one configuration to +-0.5 % (timing of issue 6).
rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 1.58e-3
  axial_length: 0.1464
  pitch_ratio: 0.236
  radius_ratio: 0.0542
  handedness: right
fluid: {viscosity: 2.7, density: 1240, gravity: 9.81}
wall: {distance_ratio: 0.273}
protocol:
  kind: buckling_time
  omega_bar_range: {min: 200, max: 600, count: 5}
  adaptive: {target_ci: 0.005, per_round: 4, max_rounds: 4, below: [0.02, 0.05]}
  threshold: 0.9
  duration_bar: 1.2
numerics: {nodes: auto, dt: auto, coupling: implicit, hydrodynamics: lsbt}
output: {sample_every_bar: 0.005}
