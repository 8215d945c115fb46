# The Table 1 contact seal after the fix the paper describes (section 3.2).
name: contact_compressor_fixed
model: contact_single
description: "the same seal after the fix of section 3.2 (springs 45 kN/m at the same force, ring 0.8 kg)"
face:
  r_inner_m: 0.120
  r_outer_m: 0.125
closing_force_n: 718.0
face_contact:
  stiffness_n_per_m: 5.0e8
  restitution: 0.3
stator_ring:
  mass_kg: 0.8
springs:
  stiffness_n_per_m: 45000.0
  force_n: 285.0
  damping_n_s_per_m: 0.0
secondary_seal:
  stiffness_n_per_m: 1.0
  damping_n_s_per_m: 200.0
  friction_n: 100.0
  preslip_stiffness_n_per_m: 5.0e7
alarms:
  STATOR_RING_SEPARATION: {ALERT: 0.5e-6, DANGER: 2.0e-6}
sources:
  face.r_inner_m: Table 1
  face.r_outer_m: "assumed: 5 mm face width (Table 1 gives the inside radius only)"
  closing_force_n: "assumed: springs 285 N (Table 1) + hydraulic 433 N = 0.75 x 0.15 MPa (Table 1) x face area (balance ratio 0.75 assumed)"
  face_contact.stiffness_n_per_m: "assumed: carbon face on hard face, contact stiffness"
  face_contact.restitution: assumed
  stator_ring.mass_kg: "section 3.2 fix: 0.8 kg"
  springs.stiffness_n_per_m: "section 3.2 fix: 45 kN/m"
  springs.force_n: Table 1
  secondary_seal.stiffness_n_per_m: "assumed: negligible elastic stiffness besides the pre-slip stiffness"
  secondary_seal.damping_n_s_per_m: assumed (O-ring damping D1)
  secondary_seal.friction_n: Table 1 (O-ring friction force 100 N)
  secondary_seal.preslip_stiffness_n_per_m: "assumed: O-ring elastic deflection before slip (2 um at 100 N)"
