# N370 natural gas pumping unit dry gas seal, three-mass model (paper Table 3, Fig. 8-11).
# SI units. Every value's source is under `sources:` (docs/presets.md).
name: n370
model: three_mass
description: N370 two-stage dry gas seal, first stage, rotor ring flexibly mounted (three-mass)
face:
  r_outer_m: 0.1125
  r_inner_m: 0.08985
  r_balance_m: 0.0945
  n_grooves: 12
  groove_bands:
    - {r_inner_m: 0.101, r_outer_m: 0.1125, angle_deg: 15.0, depth_m: 7.0e-6, ridge_to_groove: 1.0}
  stator_ra_m: 0.04e-6
  rotor_ra_m: 0.03e-6
  contact_coefficient_pa: 1.2e7
operating_point:
  p_outer_pa: 6.180e6
  p_inner_pa: 0.101e6
  temperature_k: 298.0
  speed_rpm: 5500.0
  gas: air
closing_force_n: 74843.0
rotor_ring:
  mass_kg: 3.82
  mount_stiffness_n_per_m: 5.84e6
  mount_damping_n_s_per_m: 4180.0
  hold_force_n: 8000.0
  seat_stiffness_n_per_m: 2.0e9
  stop_stiffness_n_per_m: 5.0e10
  stop_clearance_m: 50.0e-6
  restitution: 0.5
stator_ring:
  mass_kg: 0.35
spring_ring:
  mass_kg: 0.25
secondary_seal:
  stiffness_n_per_m: 5.84e6
  damping_n_s_per_m: 4180.0
springs:
  stiffness_n_per_m: 4600.0
  force_n: 46.0
alarms:
  ROTOR_RING_SEPARATION: {ALERT: 1.0e-6, DANGER: 10.0e-6}
sources:
  face: Table 3 (radii, groove radius/angle/depth/number, ridge/groove, balance radius)
  face.stator_ra_m: Table 3
  face.rotor_ra_m: Table 3
  face.contact_coefficient_pa: "assumed: Greenwood-Tripp K'E' = 3e-4 x E' (E' = 40 GPa, SiC on carbon-graphite; eta*beta*sigma = 0.05, sigma/beta = 1e-3)"
  operating_point: Table 3 (pressures, temperature, speed, air)
  closing_force_n: Table 3 (the formula from pressures and radii gives 72.61 kN, 3.0 % less; see docs/film.md)
  rotor_ring.mass_kg: Table 3
  rotor_ring.mount_stiffness_n_per_m: "assumed: equal to the stator O-ring K2 of Table 3 (same O-ring type)"
  rotor_ring.mount_damping_n_s_per_m: "assumed: equal to D'2 of Table 3"
  rotor_ring.hold_force_n: "assumed: unbalanced opening force F_op pressing the ring on its seat, 10.7 % of F_cls (the paper gives none); with it the rotor ring separates at 800 Hz / 150 um (calibration case) and is safe below about 550 Hz"
  rotor_ring.seat_stiffness_n_per_m: "assumed: contact stiffness of the ring on its seat (elastomer-backed metal face)"
  rotor_ring.stop_stiffness_n_per_m: "assumed: steel sleeve shoulder, metal-to-metal contact"
  rotor_ring.stop_clearance_m: "assumed: the paper's delta' is not given"
  rotor_ring.restitution: "assumed"
  stator_ring.mass_kg: Table 3
  spring_ring.mass_kg: Table 3
  secondary_seal.stiffness_n_per_m: Table 3 (K2 = 5.84 kN/mm)
  secondary_seal.damping_n_s_per_m: Table 3 (D'2 = 4.18 N s/mm, friction folded in)
  springs.stiffness_n_per_m: Table 3 (K_sp = 4.6 N/mm)
  springs.force_n: "assumed: 10 mm spring compression"
