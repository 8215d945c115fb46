# One block of equally spaced samples of one measured channel (a probe).
# A 20 kHz probe cannot be a message per sample: samples arrive in blocks (typically 10-50 ms).

# stamp: measurement time of samples[0] (not the time the block was sent).
# frame_id: probe id (e.g. "axial_probe_de"), used in diagnostics.
std_msgs/Header header

# Sample rate of this block [Hz]; must be finite and > 0. Sample k was measured at
# header.stamp + k / sample_rate_hz.
float64 sample_rate_hz

# The samples, in SI units: metres for the rotor face axial displacement z0 (positive towards
# the stator ring, i.e. closing the seal faces; see docs/physics.md), radians for the rotor
# face tilt angle a0 about a diametral axis.
float64[] samples
