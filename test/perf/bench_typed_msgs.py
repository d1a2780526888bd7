"""Per-tick cost of the typed interfaces (cp_walking_msgs) against the labelled arrays they
replace: encode / decode [us per message] on the 1 kHz path, message size [bytes], and the plan
message. Single process, no DDS (publish/take cost per byte is measured by bench_msg_costs.py).

Usage: .venv/bin/python test/perf/bench_typed_msgs.py [--json]   (not collected by pytest)
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from cp_walking.core.params import CONFIG_DIR
from cp_walking.core.plan.footsteps import dump_plan, load_plan, plan_from_yaml
from cp_walking.core.state import CP_COMMAND_FIELDS, STATE_FIELDS, CpCommand, EstimatedState
from cp_walking.ros import messages as M
from cp_walking.ros.layouts import LabelledLayout


def per_call(fn: Callable[[], object], n: int = 20000, repeats: int = 5) -> float:
    """Best of ``repeats`` means [us per call] (the machine is shared: best = least disturbed)."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t) / n * 1e6)
    return float(best)


def _state_row() -> np.ndarray:
    row = np.random.default_rng(0).normal(size=len(STATE_FIELDS))
    row[0] = 12.345
    for name, v in (("zmp_valid", 1.0), ("contact", 3.0), ("anchor_left", 1.0)):
        row[STATE_FIELDS.index(name)] = v
    return row


def _cmd_row() -> np.ndarray:
    row = np.random.default_rng(1).normal(size=len(CP_COMMAND_FIELDS))
    row[0] = 12.345
    for name, v in (("projected", 0.0), ("segment", 7.0), ("gait_phase", 2.0),
                    ("gait_step", 3.0), ("support", 1.0), ("swing", 2.0), ("swing_phase", 0.5)):
        row[CP_COMMAND_FIELDS.index(name)] = v
    return row


def record(name: str, fields: tuple[str, ...], codec: M.RecordCodec, row: np.ndarray,
           core: type) -> dict[str, float]:
    old = LabelledLayout(fields)
    old_enc = old.encoder()
    old_raw = old.pack_raw(row, old_enc)
    new_enc = codec.encoder()
    new_raw = new_enc.encode(row)
    msg = deserialize_message(new_raw, codec.msg_class)
    rec = core.from_array(row)  # type: ignore[attr-defined]
    out = np.empty(len(fields))
    return {
        "before_bytes": len(old_raw), "after_bytes": len(new_raw),
        "before_encode_us": per_call(lambda: old.pack_raw(row, old_enc)),
        "after_encode_us": per_call(lambda: new_enc.encode(row)),
        "before_decode_us": per_call(lambda: old.unpack_raw(old_raw)),
        "after_decode_us": per_call(lambda: codec.unpack_raw(new_raw)),
        # the whole per-tick hop as the nodes do it: record -> bytes -> record
        "before_hop_us": per_call(lambda: core.from_array(  # type: ignore[attr-defined]
            old.unpack_raw(old.pack_raw(rec.to_array(out), old_enc)))),
        "after_hop_us": per_call(lambda: core.from_array(  # type: ignore[attr-defined]
            codec.unpack_raw(new_enc.encode(rec.to_array(out))))),
        # for reference: rclpy message objects (what a plain rclpy subscriber pays)
        "rclpy_serialize_us": per_call(lambda: serialize_message(msg), 5000),
        "rclpy_deserialize_us": per_call(lambda: deserialize_message(new_raw, codec.msg_class),
                                         5000),
    }


def plan_costs() -> dict[str, float]:
    plan = load_plan(CONFIG_DIR / "paper_plan.yaml")
    old_raw = serialize_message(String(data=dump_plan(plan)))
    msg = M.plan_to_msg(plan)
    new_raw = serialize_message(msg)
    return {
        "before_bytes": len(old_raw), "after_bytes": len(new_raw),
        "before_decode_us": per_call(lambda: plan_from_yaml(
            deserialize_message(old_raw, String).data), 200, 3),
        "after_decode_us": per_call(lambda: M.plan_from_msg(
            deserialize_message(new_raw, type(msg))), 200, 3),
    }


def main() -> None:
    r = {"state": record("state", STATE_FIELDS, M.STATE_CODEC, _state_row(), EstimatedState),
         "cp_command": record("cp_command", CP_COMMAND_FIELDS, M.CP_COMMAND_CODEC, _cmd_row(),
                              CpCommand),
         "footstep_plan (paper, latched)": plan_costs()}
    if "--json" in sys.argv:
        print(json.dumps(r, indent=1))
        return
    for topic, v in r.items():
        print(f"{topic}:")
        print(f"  bytes            {v['before_bytes']:6d} -> {v['after_bytes']:6d}")
        for key in ("encode", "decode", "hop"):
            if f"before_{key}_us" in v:
                print(f"  {key:6s} [us]      {v[f'before_{key}_us']:6.2f} -> "
                      f"{v[f'after_{key}_us']:6.2f}")
        if "rclpy_serialize_us" in v:
            print(f"  rclpy objects    serialize {v['rclpy_serialize_us']:.2f} us, deserialize "
                  f"{v['rclpy_deserialize_us']:.2f} us")


if __name__ == "__main__":
    main()
