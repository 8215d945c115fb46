# NC-6.3 pumping unit dry gas seal, two-mass model (paper Table 2, Fig. 5-7).
name: nc63
model: two_mass
description: NC-6.3 two-stage dry gas seal, first stage, graphite stator ring (two-mass)
face:
  r_outer_m: 0.094
  r_inner_m: 0.075
  r_balance_m: 0.07885
  n_grooves: 12
  groove_bands:
    - {r_inner_m: 0.085, r_outer_m: 0.094, angle_deg: 15.0, depth_m: 7.0e-6, ridge_to_groove: 1.0}
  stator_ra_m: 0.04e-6
  rotor_ra_m: 0.03e-6
  contact_coefficient_pa: 6.0e6
operating_point:
  p_outer_pa: 5.2e6
  p_inner_pa: 0.1e6
  temperature_k: 298.0
  speed_rpm: 7300.0
  gas: air
closing_force_n: computed
stator_ring:
  mass_kg: 0.30
spring_ring:
  mass_kg: 0.20
secondary_seal:
  stiffness_n_per_m: 5.0e6
  damping_n_s_per_m: 3000.0
springs:
  stiffness_n_per_m: 4000.0
  force_n: 40.0
sources:
  face: Table 2
  face.stator_ra_m: "assumed: as Table 3"
  face.rotor_ra_m: "assumed: as Table 3"
  face.contact_coefficient_pa: "assumed: graphite stator (E' about 20 GPa), K'E' = 3e-4 E'"
  operating_point: Table 2
  closing_force_n: "computed: p2 pi (r2^2 - rB^2) + p1 pi (rB^2 - r1^2) + springs (Table 2 gives none)"
  stator_ring.mass_kg: "assumed: the paper gives no masses for NC-6.3 (graphite ring of this size)"
  spring_ring.mass_kg: assumed
  secondary_seal.stiffness_n_per_m: "assumed: of the order of Table 3's O-rings"
  secondary_seal.damping_n_s_per_m: assumed
  springs.stiffness_n_per_m: "assumed: of the order of Table 3's springs"
  springs.force_n: "assumed: 10 mm compression"
