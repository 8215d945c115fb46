# One alarm event: an alarm was raised (active = true) or returned to normal (active = false),
# or its management state changed (acknowledged, shelved, reset).

# Alarm kinds.
uint8 FACE_CONTACT = 1            # asperity contact of the seal faces predicted
uint8 LOW_GAP = 2                 # predicted minimum gap below a fraction of the equilibrium gap
uint8 ROTOR_RING_SEPARATION = 3   # rotor ring lifts off its seat on the rotor (three-mass seals)
uint8 STATOR_RING_SEPARATION = 4  # stator ring separates from the rotor face (contact seals)
uint8 GAP_OPENING = 5             # gap above a multiple of equilibrium (leakage)
uint8 SENSOR_FAULT = 6            # an input is stale, NaN, flat-lined or out of range: "not OK"
uint8 MODEL_FAULT = 7             # the twin could not advance (the seal is not being watched)

# Alarm levels (ALERT is the first setpoint, DANGER the second, as API 670).
uint8 ALERT = 1
uint8 DANGER = 2

# stamp: measurement time of the transition (sample time, never processing wall-clock time).
std_msgs/Header header

string seal_id
# Unique id of this alarm within the seal: "<KIND>.<LEVEL>" e.g. "LOW_GAP.DANGER",
# with a suffix for per-channel alarms, e.g. "SENSOR_FAULT.DANGER.axial".
string alarm_id
uint8 kind
uint8 level

# True: the condition is standing (raised); false: it returned to normal.
bool active

# The monitored value at the transition and the setpoint it was compared with, in `unit`
# (m for gaps and lift-off, "ratio" for fractions of the equilibrium gap, N for forces, "" for
# discrete faults).
float64 value
float64 setpoint
string unit

# Human-readable description of the event.
string text

# Alarm management (ISA-18.2): acknowledged by an operator; latched (stays standing after the
# condition returns, until reset); shelved (suppressed until shelved_until, then it comes back).
bool acknowledged
bool latched
bool shelved
builtin_interfaces/Time shelved_until

# Measurement time the alarm was first raised in its current episode.
builtin_interfaces/Time onset
# Extreme value of the monitored quantity in this episode so far (in `unit`).
float64 extreme_value
# True for the first alarm raised among the currently standing ones (first-out).
bool first_out
