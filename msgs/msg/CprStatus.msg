# Status of the chest-compression trajectory generator.
# Published by cpr-trajectory on /cpr/status (reliable, transient local).

# Compression modes (field mode). Other generators (e.g. the paper's test
# trajectory or teleoperation) may report their own mode names.
string MODE_CONTINUOUS="continuous"
string MODE_30_2="30:2"
string MODE_15_2="15:2"

# Phases (field phase).
# IDLE: no motion commanded.
# ADJUST: start position being set (teleoperation down to the chest).
# ACTIVE: compressions running.
# PAUSED: ventilation pause of the 30:2 / 15:2 modes.
# STOPPED: stopped by e-stop, a fault or a stop request.
string PHASE_IDLE="IDLE"
string PHASE_ADJUST="ADJUST"
string PHASE_ACTIVE="ACTIVE"
string PHASE_PAUSED="PAUSED"
string PHASE_STOPPED="STOPPED"

# header.stamp: time of this status.
std_msgs/Header header

# Compression mode, see MODE_*.
string mode

# Phase, see PHASE_*.
string phase

# Compressions completed since compressions were started.
uint32 compressions_done

# Measured compression rate (1/min).
float64 rate_per_min

# Measured depth of the last compression below the start position (m).
float64 depth_m

# Configured compression rate (1/min).
float64 set_rate_per_min

# Configured compression depth (m).
float64 set_depth_m

# Time until the next ventilation pause (s); 0 in continuous mode or while paused.
float64 next_pause_in_s

# Compressions left until the next ventilation pause; 0 in continuous mode.
uint32 compressions_until_pause

# True while the e-stop is latched.
bool estop
