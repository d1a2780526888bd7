"""Per-message rclpy costs in one process: publish(), serialize, deserialize (us per call).

Usage: .venv/bin/python test/perf/bench_msg_costs.py   (not collected by pytest)
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("ROS_DOMAIN_ID", str(30 + os.getpid() % 60))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402


def per_call(fn: object, n: int = 2000) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e6


def main() -> None:
    rclpy.init()
    node = rclpy.create_node("bench_msg_costs")
    js = JointState(name=[f"j{i}" for i in range(12)], position=[0.0] * 12, velocity=[0.0] * 12,
                    effort=[0.0] * 12)
    st = Float64MultiArray(data=[0.1] * 30)
    st.layout.dim = [MultiArrayDimension(label=",".join(f"s{i}" for i in range(30)), size=30)]
    msgs = {"Clock": Clock(), "JointState12": js, "Imu": Imu(), "WrenchStamped": WrenchStamped(),
            "F64MA30+labels": st, "F64MA12": Float64MultiArray(data=[0.0] * 12)}
    for name, m in msgs.items():
        pub = node.create_publisher(type(m), f"/b_{name.replace('+', '_')}", 10)
        sub = node.create_subscription(type(m), f"/b_{name.replace('+', '_')}",
                                       lambda _m: None, 10)
        time.sleep(0.2)
        raw = serialize_message(m)
        t_pub = per_call(lambda: pub.publish(m))  # noqa: B023
        t_pub_raw = per_call(lambda: pub.publish(raw))  # noqa: B023
        t_ser = per_call(lambda: serialize_message(m))  # noqa: B023
        t_de = per_call(lambda: deserialize_message(raw, type(m)))  # noqa: B023
        t_take = per_call(lambda: sub.handle.take_message(sub.msg_type, False), 200)  # noqa: B023
        print(f"{name:15s} {len(raw):5d} B  publish {t_pub:5.1f}  publish(bytes) {t_pub_raw:5.1f}"
              f"  serialize {t_ser:5.1f}  deserialize {t_de:5.1f}  take {t_take:5.1f} us")
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
