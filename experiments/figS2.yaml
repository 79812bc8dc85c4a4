# Figs. S1 and S2 after buckling: the representative rod of Fig. 3 (same rod, fluid and
# numerics as experiments/fig3.yaml), constant rotation to t_bar = 1.5 (the transients of
# Fig. S2 end by t_bar ~ 1 with the wall, ~1.25 without), D_bar = 0.342 and no wall.
# A constant run does not stop at buckling, only at wall contact or at the end.
# omega_bar:
#   341 - the paper's value. In helix the rod does not buckle there (omega_bar_b ~ 367 at
#         D_bar = 0.342, ~396 without a wall; docs/validation.md), so these runs show
#         helix's unbuckled strains.
#   420, 453 - the paper gives no omega_bar_b for this rod, only that its omega_bar = 341 run
#         is buckled at t_bar ~ 0.39 (Figs. 3a3, S1a3). Eq. S6, tau = C_tau/(omega - omega_b),
#         with helix's own fit (docs/figures/validation/fig7.csv, wall-shifts experiment:
#         omega_bar_b = 367.3, C_tau = 20.4 interpolated to D_bar = 0.342 between 0.273 and
#         0.4; 396.3, 22.1 without a wall) gives the omega_bar at which helix's rod buckles
#         at the same t_bar = 0.39: omega_bar_b + C_tau/0.39 = 419.6 (D_bar = 0.342) and
#         452.9 (no wall), both +14.3 % above helix's threshold. The sweep is a Cartesian
#         product, so each omega_bar runs with and without the wall (6 runs).
# Snapshots every t_bar = 0.01 so that t_bar = 0, 0.20, 0.39, 0.75 (Fig. S1a) are stored.
#   helix run experiments/figS2.yaml --workers 2
#   helix report --figure S2 --experiment figS2 --out docs/figures/validation   (also S1)
name: figS2
description: Representative rod, constant omega_bar = 341, 420, 453 to t_bar = 1.5, D_bar = 0.342 and no wall (Figs. S1, S2 after buckling).
rod:
  young_modulus: 1.255e6           # E [Pa]
  poisson_ratio: 0.5               # nu
  density: 1273                    # rho_r [kg/m^3]
  cross_section_radius: 1.58e-3    # r0 [m]
  axial_length: 0.1464             # l [m]
  pitch_ratio: 0.236               # lambda / l
  radius_ratio: 0.0542             # r_h / l
  handedness: right
fluid: {viscosity: 2.7, density: 1240, gravity: 9.81}   # mu [Pa s], rho_m [kg/m^3]
wall: {distance_ratio: 0.342}      # D / l
protocol:
  kind: constant
  omega_bar: 341                   # omega mu l^4 / EI (Eq. 21)
  duration_bar: 1.5                # t EI / (mu l^4) (Eq. 23)
numerics: {nodes: auto, dt: auto, coupling: implicit, hydrodynamics: lsbt}
output: {sample_every_bar: 0.005, snapshot_every_bar: 0.01}
sweep:
  wall.distance_ratio: [0.342, null]
  protocol.omega_bar: [341, 420, 453]
