# The alarms standing now for one seal, republished on every change (reliable, transient-local,
# depth 1: a late-joining consumer gets the current state at once).
# An alarm stands while it is active, or while it has returned but is still unacknowledged
# or latched.

# stamp: measurement time of the last change.
std_msgs/Header header
string seal_id

# The standing alarms, in order of their onset; each as its last SealAlarm event.
SealAlarm[] alarms

# alarm_id of the first alarm raised of those standing (first-out), empty when none stands.
string first_out_alarm_id
