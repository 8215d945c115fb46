# Expected outcomes of the shipped bags, read by test/test_analyze.py and test/test_replay.py.
#
# Measured by running the analysis (`python scripts/make_bags.py --measure`, which runs
# seal_monitor.analysis.analyze_bag with each bag's preset), not written from theory; the
# paper's expectation is noted beside it. `python scripts/make_bags.py --check` compares.
#
# Per bag:
#   preset:  the seal preset to analyse it with
#   expect:  alarm kinds that must be raised (at ALERT level or above)
#   forbid:  alarm kinds that must not appear at all
#   measured: what the analysis gave when this file was written (informative, not checked)
#   paper:   what the paper (shared/seed) reports for the case
# Kinds neither expected nor forbidden may come and go while the physics is refined.
version: 1
all_kinds: &all [FACE_CONTACT, LOW_GAP, ROTOR_RING_SEPARATION, STATOR_RING_SEPARATION,
                 GAP_OPENING, SENSOR_FAULT, MODEL_FAULT]
bags:
  n370_healthy:
    preset: n370
    expect: []
    forbid: *all
    measured: "no alarm; gap 3.023-3.031 um (equilibrium 3.027 um)"
    paper: "healthy operation"
  n370_separation_800hz:
    preset: n370
    expect: [ROTOR_RING_SEPARATION]
    forbid: [FACE_CONTACT, STATOR_RING_SEPARATION, SENSOR_FAULT, MODEL_FAULT]
    measured: >-
      ROTOR_RING_SEPARATION ALERT onset 0.098 s, DANGER 0.107 s (lift-off up to 51.7 um);
      gap 2.27-4.67 um
    paper: "rotor ring separates at t = 0.19 s; gap 0.85-5.67 um, then 0.25-8.09 um"
  type28sc_stage2_healthy:
    preset: type28sc_stage2
    expect: []
    forbid: *all
    measured: "no alarm; gap 7.89-8.96 um (equilibrium 8.42 um)"
    paper: "healthy operation"
  type28sc_stage2_separation_500hz:
    preset: type28sc_stage2
    expect: [ROTOR_RING_SEPARATION]
    forbid: [STATOR_RING_SEPARATION, SENSOR_FAULT, MODEL_FAULT]
    measured: >-
      ROTOR_RING_SEPARATION ALERT 0.095 s, DANGER 0.111 s; GAP_OPENING ALERT 0.117 s,
      DANGER 0.171 s; LOW_GAP ALERT 0.123 s; gap 2.17-83.7 um, lift-off up to 30.6 um
    paper: "rotor ring separation under the measured 500 Hz / 55 um (confirmed on disassembly)"
  nc63_healthy:
    preset: nc63
    expect: []
    forbid: *all
    measured: "no alarm; gap 3.366-3.480 um (equilibrium 3.424 um)"
    paper: "100 Hz: no impact"
  nc63_impact_200hz:
    preset: nc63
    # The paper reports impacts between the seal rings here; the model raises nothing
    # (gap 3.27-3.54 um). Reported to the lead rather than tuned: no kind is expected.
    expect: []
    forbid: [STATOR_RING_SEPARATION, ROTOR_RING_SEPARATION, SENSOR_FAULT, MODEL_FAULT]
    measured: "no alarm; gap 3.27-3.54 um (equilibrium 3.42 um): DISAGREES with the paper"
    paper: "impact between the seal rings above 200 um axial with 1 mrad at 200 Hz (Fig. 7)"
  contact_compressor_healthy:
    preset: contact_compressor
    expect: []
    forbid: *all
    measured: "no alarm; faces in contact throughout (separation 0)"
    paper: "contact mode outside the separation band"
  contact_compressor_separation_390hz:
    preset: contact_compressor
    expect: [STATOR_RING_SEPARATION]
    forbid: [FACE_CONTACT, LOW_GAP, GAP_OPENING, ROTOR_RING_SEPARATION, SENSOR_FAULT,
             MODEL_FAULT]
    measured: "STATOR_RING_SEPARATION ALERT onset 0.065 s, DANGER 0.073 s; separation up to 21.9 um"
    paper: "separation of several um in the band 2325-2625 rad/s (Fig. 3)"
