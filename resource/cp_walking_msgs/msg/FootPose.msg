# Foothold in the world frame: sole centre x, y [m] and yaw [rad]; since the 3D footholds
# (issue 21) also the sole centre height z [m] and the sole's roll and pitch [rad]
# (R = Rz(yaw) Ry(pitch) Rx(roll)), all 0 on the flat floor. Bags recorded before read with
# z = roll = pitch = 0 (cp_walking.ros.bags.reader).
float64 x
float64 y
float64 yaw
float64 z
float64 roll
float64 pitch
