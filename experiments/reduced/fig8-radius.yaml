# Reduced variant of experiments/fig8-radius.yaml: the same rod, fluid, wall distances (a subset) and
# protocol, with fewer points, shorter runs and a coarser rod (40 nodes instead of the
# paper's rule, N ~ 100; reduced_ratio 0.5 keeps the inversion error E of Eq. S5 near 5%,
# the paper's criterion, where N* = N/3 = 13 hat functions would give E ~ 25%). Meant to
# finish in minutes (--workers 2 halves it) and to exercise the whole chain; its numbers
# are not the validation numbers.
# The threshold moves with the geometry: at 40 nodes with rho_m = rho_r, no wall, a first
# pass gave omega_bar_b ~ 340, 420, 580 for lambda/l = 0.2, 0.236, 0.3 and ~310 for
# r_h/l = 0.06, 10-16% lower at D_bar = 0.2; the adaptive rounds place the runs around
# each threshold (two rounds, to +-3 %).
#   helix run experiments/reduced/fig8.yaml --workers 2
#   helix run experiments/reduced/fig8-radius.yaml --workers 2 && helix report --figure 8
name: fig8-radius-reduced
description: Reduced Fig. 8 a2, b2 (40 nodes, 2 radii).
rod:
  young_modulus: 1.255e6
  poisson_ratio: 0.5
  density: 1273
  cross_section_radius: 1.58e-3
  axial_length: 0.1464
  pitch_ratio: 0.236
  radius_ratio: 0.0542
  handedness: right
fluid: {viscosity: 2.7, density: 1273, gravity: 9.81}   # rho_m = rho_r (Sec. V)
wall: {distance_ratio: 0.2}
protocol:
  kind: buckling_time
  omega_bar_range: {min: 80, max: 2000, count: 5, spacing: geometric}
  adaptive: {target_ci: 0.03, per_round: 3, max_rounds: 2, below: [0.03]}
  threshold: 0.9
  duration_bar: 0.5
numerics: {nodes: 40, reduced_ratio: 0.5, dt: auto, coupling: implicit, hydrodynamics: lsbt}
output: {sample_every_bar: 0.005}
sweep:
  rod.radius_ratio: [0.08]
  wall.distance_ratio: [0.2, null]
