# The CP controller's fall detection from the sensors (cp_walking cp_controller; latched, published
# once: the first control tick at which a criterion of cp_walking.core.control.fall_detection holds).
# header.stamp: sim time of that tick (tick k is k * 1 ms, exact); header.frame_id: world.
# Each criterion's value and threshold are in its unit: capture_point [m] (the CP's distance
# outside the hull of both soles), tilt [rad] (pelvis tilt from the vertical, IMU), com_drop [m]
# (estimated CoM below the planned CoM height), no_contact [s] (time without a foot in contact).
string CAPTURE_POINT="capture_point"
string TILT="tilt"
string COM_DROP="com_drop"
string NO_CONTACT="no_contact"

std_msgs/Header header
uint64 tick               # the detection tick (header.stamp = tick * 1 ms)
string criterion          # the first criterion that held (in the order of criteria): a constant
float64 value             # that criterion's value, in its unit
float64 threshold         # its limit (fall_cp_distance, fall_tilt, fall_com_drop,
                          # fall_no_contact_time)
string[] criteria         # every criterion, in the detector's order (the four constants)
float64[] values          # each criterion's value at that tick, in its unit (as criteria)
float64[] thresholds      # each criterion's limit (as criteria)
string description        # the human text for logs (FallEvent.describe(): "<criterion>: ...")
