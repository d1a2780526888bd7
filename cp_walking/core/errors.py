"""The errors cp_walking raises on purpose: one base, :class:`CpWalkingError`.

A node catches :class:`CpWalkingError` only: such an error is about the *input* (a message, a
parameter, a plan, the robot's state) and the node logs it, naming the culprit, and keeps
running. Anything else is a bug and propagates. Each class also derives from the built-in
exception it refines (``ValueError``, ``RuntimeError``), so callers that predate the hierarchy
keep working.

The ROS side and the applications add their own subclasses next to the code that raises them
(``cp_walking.ros.cdr.CdrError``, ``cp_walking.ros.messages.MessageError``,
``cp_walking.ros.bags.reader.BagError``, ``cp_walking.app.suite.SuiteError``, ...).
"""

from __future__ import annotations


class CpWalkingError(Exception):
    """Base of every error cp_walking raises deliberately (see the module docstring)."""


class InputError(CpWalkingError, ValueError):
    """A value given to the core is unusable: wrong shape, sign or range, or out of order;
    the message names the quantity."""


class NonFiniteInputError(InputError):
    """A core input holds NaN or inf; the message names the offending quantity."""


class ParameterError(CpWalkingError, ValueError):
    """A parameter is missing, of the wrong type or out of range; the message names it."""


class PlanError(CpWalkingError, ValueError):
    """Invalid footstep plan; the message names the step or com_height knot index (if any)
    and the field."""

    def __init__(self, message: str, step_index: int | None = None,
                 field_name: str | None = None, knot_index: int | None = None) -> None:
        super().__init__(message)
        self.step_index = step_index
        self.field_name = field_name
        self.knot_index = knot_index


class RobotModelError(CpWalkingError, ValueError):
    """The robot description (MJCF) lacks something the controller needs, or its layout is
    not the one a solver was written for; the message names the element."""


class UnreachableError(CpWalkingError, ValueError):
    """A posture the walk needs (the initial stance, a standing configuration) is out of the
    legs' reach; the message gives the IK's reason."""


class NoContactError(CpWalkingError, ValueError):
    """g + z_ddot <= 0: the ground cannot push (flight phase), so no ZMP can realise (17)."""


class InsufficientNormalForceError(CpWalkingError, ValueError):
    """The vertical force is too small for a centre of pressure to exist (no contact)."""


class EstimationError(CpWalkingError, RuntimeError):
    """The sensor data cannot be estimated from (a frame not after the previous one). A fall
    is not an error: the CP controller detects it (:mod:`cp_walking.core.control.
    fall_detection`) and the stages go on with a safe posture."""
