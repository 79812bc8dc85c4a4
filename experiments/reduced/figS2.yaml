# Reduced variant of experiments/figS2.yaml: the same rod, fluid, wall distances and
# protocol kind, one omega_bar above the threshold, a shorter run and a coarser rod (40 nodes
# instead of the paper's rule, N ~ 100; reduced_ratio 0.5 keeps the inversion error E of
# Eq. S5 near 5%). At 40 nodes the threshold is higher than at N ~ 100: a first pass without
# a wall (t_bar <= 1) left omega_bar = 480 unbuckled (h_bar ~ 1.07) and buckled 520 at
# t_bar = 0.49, 560 at 0.28, 620 at 0.18. 560 buckles with and without the wall, and t_bar = 1.0
# leaves a stretch after buckling. Meant to exercise the chain (tests/test_figS2_slow.py);
# its numbers are not the validation numbers.
#   helix run experiments/reduced/figS2.yaml --workers 2
#   helix report --figure S2 --experiment figS2-reduced   (also S1)
name: figS2-reduced
description: Reduced Figs. S1, S2 after buckling (40 nodes, omega_bar = 560, t_bar <= 1).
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
wall: {distance_ratio: 0.342}
protocol:
  kind: constant
  omega_bar: 560
  duration_bar: 1.0
numerics: {nodes: 40, reduced_ratio: 0.5, dt: auto, coupling: implicit, hydrodynamics: lsbt}
output: {sample_every_bar: 0.005, snapshot_every_bar: 0.01}
sweep:
  wall.distance_ratio: [0.342, null]
