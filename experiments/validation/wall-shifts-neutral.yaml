# Investigation for docs/validation.md: how much of the Sec. IV wall shifts comes from the net
# weight of the rod (rho_r = 1273 > rho_m = 1240: the helix sags towards the wall)?
# experiments/fig7.yaml with rho_m = rho_r (no net weight, as the paper's Fig. 8) at
# D_bar = 0.143, 0.273 and without a wall.
#   helix run experiments/validation/wall-shifts-neutral.yaml --workers 2
#   helix report --figure 7 --experiment wall-shifts-neutral --partial
name: wall-shifts-neutral
description: Figs. 5-7 shifts without net weight (rho_m = rho_r, as in Fig. 8).
rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 1.58e-3
  axial_length: 0.1464
  pitch_ratio: 0.236
  radius_ratio: 0.0542
  handedness: right
fluid: {viscosity: 2.7, density: 1273, gravity: 9.81}
wall: null
protocol:
  kind: buckling_time
  omega_bar_range: {min: 200, max: 600, count: 5}
  adaptive: {target_ci: 0.005, per_round: 4, max_rounds: 4, below: [0.02, 0.05]}
  threshold: 0.9
  duration_bar: 1.2
numerics: {nodes: auto, dt: auto, coupling: implicit, hydrodynamics: lsbt}
output: {sample_every_bar: 0.005}
sweep:
  wall.distance_ratio: [0.143, 0.273, null]
