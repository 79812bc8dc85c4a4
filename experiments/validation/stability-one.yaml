# Issue 12 item 6 timing: omega_b of the SAME configuration as omega-b-one.yaml (the
# representative rod at D_bar = 0.273, same rod, fluid, wall, numerics and omega_bar range
# 200-600) by the stability of its periodic orbit, to 0.1 % (half the final bracket <= 1e-3
# omega_b). One point is one run: it uses one core.
#   python benchmarks/stability_speed.py --tau      (this and omega-b-one.yaml in one run)
name: stability-one
description: omega_b of one configuration by stability (timing of issue 12).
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
  kind: stability
  omega_bar_range: {min: 200, max: 600}
  target: 1.0e-3
numerics: {nodes: auto, dt: auto, coupling: implicit, hydrodynamics: lsbt}
