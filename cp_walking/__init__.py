"""cp_walking: Capture Point walking control (Englsberger & Ott, extended CP tracking).

The modules of this package form a pure Python/numpy control core: nothing here imports
rclpy. The ROS 2 nodes live in :mod:`cp_walking.nodes` and only convert messages.
"""

__version__ = "0.1.0"
