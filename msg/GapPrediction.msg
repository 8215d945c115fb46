# The digital twin's output for one input block of rotor/axial_displacement.

# stamp: the same measurement time as the input block it answers (time of gap_m[0]).
# frame_id: the input block's frame_id (probe id).
std_msgs/Header header

# Seal this twin watches (node parameter seal_id) and the model that predicted it
# (preset name and chain type, e.g. "n370 (three-mass)").
string seal_id
string model

# Sample rate of gap_m and of the per-sample arrays below [Hz] (the input block's rate).
float64 sample_rate_hz

# Predicted minimum face gap over the seal face, one value per input sample [m]
# (axial gap minus radius times relative tilt, minimised around the face; 0 = faces touch).
float64[] gap_m
# Minimum, maximum and mean of gap_m over this block [m].
float64 gap_min_m
float64 gap_max_m
float64 gap_mean_m
# Static equilibrium gap of this seal at its operating point [m] (alarm fractions refer to it).
float64 gap_equilibrium_m

# Rotor ring lift-off from its seat on the rotor face (delta0 >= 0), one value per sample [m].
# Empty for models whose rotor ring is rigid on the rotor (one- and two-mass seals).
float64[] rotor_ring_liftoff_m
# Largest lift-off in this block [m] (0 when the model has no flexibly mounted rotor ring).
float64 rotor_ring_liftoff_max_m

# Contact seals: largest separation of the stator ring from the rotor face in this block [m]
# (0 while in contact; 0 for gas seals).
float64 stator_ring_separation_max_m

# Face contact: true if the faces were in asperity contact at any sample of this block;
# the fraction of samples in contact [-] and the largest asperity contact force [N].
bool face_contact
float64 face_contact_fraction
float64 contact_force_max_n

# Interfaces of the ring chain (from the rotor face outwards, e.g. "rotor_seat", "rotor_stop",
# "face", "o_ring", "springs") and whether each was in contact (closed) at any sample of the block.
string[] interface_names
bool[] interface_contact

# Ring names and their axial displacement from static equilibrium at the last sample [m].
string[] ring_names
float64[] ring_z_m

# True when the rotor face angle was used; false when the twin runs axial-only.
bool angle_used

# Input samples of this block that were rejected (NaN, out of range, ...) and replaced by the
# twin's hold value; see /diagnostics for the reason. Counted, never dropped silently.
uint32 samples_rejected
