"""Labelled ``std_msgs/Float64MultiArray``: ``layout.dim[0].label`` holds the comma-separated
field names, checked on every unpack."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from cp_walking.ros.cdr import LabelledArrayEncoder, decode_f64_array
from cp_walking.ros.errors import CdrError, LabelError


@dataclass(frozen=True)
class LabelledLayout:
    """Field names of a labelled ``std_msgs/Float64MultiArray`` (fixed order)."""

    names: tuple[str, ...]

    def __post_init__(self) -> None:
        bad = [n for n in self.names if not n or "," in n or n != n.strip()]
        if bad or len(set(self.names)) != len(self.names):
            raise ValueError(f"invalid or duplicate field names: {self.names!r}")

    @property
    def label(self) -> str:
        """The comma-separated label carried in ``layout.dim[0].label``."""
        return ",".join(self.names)

    def pack(self, values: Sequence[float] | NDArray[np.float64],
             msg: Float64MultiArray | None = None) -> Float64MultiArray:
        """Fill (or create) a message with ``values`` in field order; all must be finite."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"expected {len(self.names)} values, got shape {arr.shape}")
        self._check_finite(arr, "pack")
        if msg is None:
            msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=self.label, size=len(self.names),
                                              stride=len(self.names))]
        msg.data = arr
        return msg

    def encoder(self) -> LabelledArrayEncoder:
        """Serializer of this layout for ``publish(bytes)`` (see :meth:`pack_raw`)."""
        return LabelledArrayEncoder(self.label, len(self.names))

    def pack_raw(self, values: NDArray[np.float64], encoder: LabelledArrayEncoder) -> bytes:
        """:meth:`pack` as serialized bytes (``encoder`` from :meth:`encoder`); all finite."""
        arr = np.asarray(values, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"expected {len(self.names)} values, got shape {arr.shape}")
        self._check_finite(arr, "pack")
        return encoder.encode(arr)

    def pack_dict(self, values: dict[str, float]) -> Float64MultiArray:
        """Pack ``{field: value}`` (exactly the layout's fields)."""
        if set(values) != set(self.names):
            raise LabelError(f"fields {sorted(set(values) ^ set(self.names))} do not match")
        return self.pack([values[n] for n in self.names])

    def unpack(self, msg: Float64MultiArray, source: str = "message") -> NDArray[np.float64]:
        """Values of ``msg`` in field order; raises LabelError on label mismatch or NaN/inf."""
        dims = msg.layout.dim
        return self.check_values(dims[0].label if dims else "", msg.data, source)

    def unpack_raw(self, raw: bytes, source: str = "message") -> NDArray[np.float64]:
        """:meth:`unpack` of a serialized message (``raw=True`` subscription), no rclpy objects.

        Raises LabelError as :meth:`unpack` (a malformed CDR buffer too)."""
        try:
            labels, data = decode_f64_array(raw)
        except CdrError as exc:
            raise LabelError(f"{source}: malformed Float64MultiArray: {exc}") from None
        return self.check_values(labels[0] if labels else "", data, source)

    def check_values(self, label: str, data: Any, source: str) -> NDArray[np.float64]:
        """Checked copy of ``data`` [float64] given the message's label (see :meth:`unpack`)."""
        if label != self.label:
            got = label.split(",") if label else []
            diff = [f"{i}: {g!r} != {w!r}" for i, (g, w) in enumerate(zip(got, self.names,
                                                                           strict=False))
                    if g != w]
            raise LabelError(f"{source}: labels do not match (got {len(got)} fields, want "
                             f"{len(self.names)}; first differences {diff[:3]})")
        arr = np.array(data, dtype=float)
        if arr.shape != (len(self.names),):
            raise LabelError(f"{source}: {arr.size} values for {len(self.names)} fields")
        self._check_finite(arr, source)
        return arr

    def unpack_dict(self, msg: Float64MultiArray, source: str = "message") -> dict[str, float]:
        """``{field: value}`` of ``msg`` (same checks as :meth:`unpack`)."""
        return dict(zip(self.names, self.unpack(msg, source).tolist(), strict=True))

    def _check_finite(self, arr: NDArray[np.float64], source: str) -> None:
        if math.isfinite(arr.dot(arr)):  # a finite sum of squares: all finite (1 kHz path)
            return
        bad = np.flatnonzero(~np.isfinite(arr))  # NaN/inf, or an overflow of huge values
        if bad.size:
            fields = ", ".join(f"{self.names[i]}={float(arr[i])!r}" for i in bad[:5])
            raise LabelError(f"{source}: non-finite field(s) {fields}")
