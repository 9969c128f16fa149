"""Exceptions of momentum-wbc: one base class and narrow subclasses that keep their context."""

from __future__ import annotations


class WbcError(Exception):
    """Base class of every error raised by momentum-wbc."""


class InputError(WbcError, ValueError):
    """An argument has the wrong shape, a non-finite value or an out-of-range value.

    Subclasses ``ValueError`` so callers may catch either. The message names the argument.
    """


class RobotNotFound(InputError):
    """Unknown robot name or missing robot file.

    Args:
        name: the name or path asked for.
        known: the names that are available.
    """

    def __init__(self, name: str, known: list[str]):
        self.name = name
        self.known = sorted(known)
        super().__init__(f"robot {name!r} not found; known robots: {self.known} or a path to a URDF file")


class JointNotFound(InputError):
    """A joint name is not in the model.

    Args:
        name: the joint asked for.
        joints: the model's joint names.
        hint: where the name came from, or what to do instead (appended to the message).
    """

    def __init__(self, name: str, joints: list[str], hint: str = ""):
        self.name = name
        self.joints = list(joints)
        extra = f" {hint}" if hint else ""
        super().__init__(f"joint {name!r} not in the model{extra}; joints: {self.joints}")


class FrameNotFound(InputError):
    """A frame name is not in the model.

    Args:
        name: the frame asked for.
        frames: the model's frame names.
    """

    def __init__(self, name: str, frames: list[str]):
        self.name = name
        self.frames = list(frames)
        super().__init__(f"frame {name!r} not in the model; frames: {self.frames}")


class SolverNotFound(InputError):
    """A QP backend name that qpsolvers does not have installed."""

    def __init__(self, name: str, available: list[str]):
        self.name = name
        self.available = sorted(available)
        super().__init__(
            f"QP solver {name!r} is not installed; available: {self.available} "
            "(pip install qpsolvers[open_source_solvers] for more)"
        )


class QPFailure(WbcError):
    """A QP returned no usable solution. Raised only when the caller asks for it (``raise_on_failure``)."""
