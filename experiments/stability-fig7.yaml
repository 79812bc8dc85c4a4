# Fig. 7 by stability (issue 12): omega_b of fig7's points (no wall and the nine wall distances)
# as the loss of stability of the periodic orbit: the growth rate sigma(omega) of the leading
# Floquet multiplier, its root by Brent's method in the bracket to the relative precision
# `target` (helix_cli.stability; docs/analysis.md "omega_b by stability"). No threshold on
# h_bar, no duration, no fit. Each point is one run; each evaluated omega is one
# stability_results row, stored as it is computed (an interrupted point resumes without
# recomputing them). The rod, fluid and numerics are fig7's, so the group rows
# (omega_b_method 'stability') compare like for like with fig7's tau-fit:
#   helix run experiments/stability-fig7.yaml --workers 2
#   helix report --figure 7 --method both        (fig7's tau-fit and these overlaid)
#   helix report --figure stability              (sigma_bar(omega_bar) and the unstable mode)
# Cost (N = 100, 2 cores, session 10): 65-84 s for the 10 points, 4-8 omegas per point
# (`python benchmarks/stability_speed.py --fig7`; docs/performance.md).
name: stability-fig7
description: omega_b vs D_bar by the stability of the periodic orbit (Fig. 7, issue 12).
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
wall: null
protocol:
  kind: stability
  omega_bar_range: {min: 250, max: 450}
  target: 1.0e-3
numerics: {nodes: auto, dt: auto, coupling: implicit, hydrodynamics: lsbt}
sweep:
  wall.distance_ratio: [0.12, 0.143, 0.17, 0.2, 0.273, 0.4, 0.6, 1.0, 2.0, null]
