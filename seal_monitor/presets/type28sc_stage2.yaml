# John Crane Type 28SC, second stage, three-mass model (paper Table 3 and section 5.2).
name: type28sc_stage2
model: three_mass
description: John Crane Type 28SC second stage (17.3 kPa drop), rotor ring held on its inner stop
face:
  r_outer_m: 0.05418
  r_inner_m: 0.04135
  r_balance_m: 0.0426
  n_grooves: 8
  groove_bands:
    - {r_inner_m: 0.05015, r_outer_m: 0.05418, angle_deg: 21.0, depth_m: 5.0e-6, ridge_to_groove: 5.85}
    - {r_inner_m: 0.0464, r_outer_m: 0.05015, angle_deg: 6.5, depth_m: 12.5e-6, ridge_to_groove: 5.85}
  stator_ra_m: 0.04e-6
  rotor_ra_m: 0.03e-6
  contact_coefficient_pa: 1.2e7
operating_point:
  p_outer_pa: 0.1186e6
  p_inner_pa: 0.101e6
  temperature_k: 394.0
  speed_rpm: 30000.0
  gas: natural_gas
closing_force_n: 454.0
rotor_ring:
  mass_kg: 0.7385
  mount_stiffness_n_per_m: 1.25e6
  mount_damping_n_s_per_m: 1486.0
  hold_force_n: 200.0
  seat_stiffness_n_per_m: 5.0e8
  stop_stiffness_n_per_m: 1.0e10
  stop_clearance_m: 30.0e-6
  restitution: 0.5
stator_ring:
  mass_kg: 0.0976
spring_ring:
  mass_kg: 0.0768
secondary_seal:
  stiffness_n_per_m: 1.25e6
  damping_n_s_per_m: 1486.0
springs:
  stiffness_n_per_m: 4200.0
  force_n: 3.1
alarms:
  ROTOR_RING_SEPARATION: {ALERT: 1.0e-6, DANGER: 10.0e-6}
sources:
  face: "Table 3 (two groove bands 50.15 and 46.4 mm: the outer band 21 deg / 5 um, the inner 6.5 deg / 12.5 um, both with ridge/groove 5.85)"
  face.contact_coefficient_pa: "assumed: as n370"
  operating_point: Table 3 (natural gas at 394 K, 30000 rpm)
  closing_force_n: Table 3 (formula gives 450.9 N + springs 3.1 N)
  rotor_ring.mass_kg: Table 3
  rotor_ring.mount_stiffness_n_per_m: "assumed: equal to K2 of Table 3"
  rotor_ring.mount_damping_n_s_per_m: "assumed: equal to D'2 of Table 3"
  rotor_ring.hold_force_n: "assumed: the paper says the ring is pressed on its inner stop by the O-ring squeezed 0.4 mm and the external pressure; 200 N makes it separate at the measured 500 Hz / 55 um (calibration case)"
  rotor_ring.seat_stiffness_n_per_m: assumed
  rotor_ring.stop_stiffness_n_per_m: assumed (metal shoulder)
  rotor_ring.stop_clearance_m: assumed
  rotor_ring.restitution: assumed
  stator_ring.mass_kg: Table 3
  spring_ring.mass_kg: Table 3
  secondary_seal.stiffness_n_per_m: Table 3 (K2 = 1.25 kN/mm)
  secondary_seal.damping_n_s_per_m: Table 3 (D'2 = 1.486 N s/mm)
  springs.stiffness_n_per_m: Table 3 (4.2 N/mm)
  springs.force_n: "computed: table closing force 454 N minus the hydraulic 450.9 N"
