"""The :class:`Finding` type, the report that collects findings, and message helpers."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Literal

from mrms.errors import URDFError, URDFPhysicsError, URDFStructureError

__all__ = ["Finding", "raise_for_errors"]

_log = logging.getLogger(__package__)  # "mrms.robots.validation", as before the split

_MAX_LISTED = 12  # at most this many names are listed in one message

_Severity = Literal["error", "warning", "info"]


@dataclass(frozen=True)
class Finding:
    """One problem found in a URDF.

    Attributes:
        severity: ``"error"`` (the URDF is refused), ``"warning"`` (usable,
            but probably not what the author meant) or ``"info"``.
        code: Short stable identifier, e.g. ``"mass-nonpositive"``.
        element: The offending element, e.g. ``"link 'link2'"``,
            ``"joint 'elbow'"``, ``"robot"`` or ``"file"``.
        message: A full sentence naming the file and the element.
        error_type: The exception class to raise for an error; ``None`` for
            warnings and infos.
    """

    severity: _Severity
    code: str
    element: str
    message: str
    error_type: type[URDFError] | None

    def __post_init__(self) -> None:
        """Check that the severity and the error type agree.

        Raises:
            ValueError: If the severity is unknown, if an error has no
                exception class, or if a warning or info has one.
        """
        if self.severity not in ("error", "warning", "info"):
            raise ValueError(f"Finding.severity must be error, warning or info: {self.severity!r}")
        if (self.severity == "error") != (self.error_type is not None):
            raise ValueError("Finding.error_type must be set for errors and only for errors")


def raise_for_errors(findings: Sequence[Finding]) -> None:
    """Raise the exception of the first error finding, if there is one.

    The message is the first error's message; when there are more errors, a
    short list of their codes and elements is appended in brackets.

    Args:
        findings: Findings from :func:`validate_urdf_tree` or
            :func:`check_model_masses`.

    Raises:
        URDFError: The first error's ``error_type`` (a subclass of
            :class:`~mrms.errors.URDFError`) with its message.
    """
    errors = [f for f in findings if f.severity == "error"]
    if not errors:
        return
    message = errors[0].message
    rest = errors[1:]
    if rest:
        listed = "; ".join(f"{f.code} at {f.element}" for f in rest[:_MAX_LISTED])
        if len(rest) > _MAX_LISTED:
            listed += f"; ... ({len(rest) - _MAX_LISTED} more)"
        message += f" [{len(rest)} more error(s): {listed}]"
    raise (errors[0].error_type or URDFError)(message)


# --------------------------------------------------------------------------- helpers


def _q(name: object, limit: int = 80) -> str:
    """Quote a name taken from the file for a message, keeping it short."""
    text = str(name)
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _names(names: Sequence[str], limit: int = 80) -> str:
    """Format names for a message as a list, eliding a long tail."""
    shown = ", ".join(_q(n, limit) for n in names[:_MAX_LISTED])
    if len(names) > _MAX_LISTED:
        shown += f", ... ({len(names) - _MAX_LISTED} more)"
    return f"[{shown}]"


def _link(name: str) -> str:
    return f"link {_q(name)}"


def _joint(name: str) -> str:
    return f"joint {_q(name)}"


@dataclass
class _Report:
    """Collects findings for one source, formatting the messages."""

    source: str
    findings: list[Finding] = field(default_factory=list)

    def error(self, cls: type[URDFError], code: str, element: str, what: str) -> None:
        message = f"{self.source}: {element}: {what}"
        self.findings.append(Finding("error", code, element, message, cls))

    def structure(self, code: str, element: str, what: str) -> None:
        self.error(URDFStructureError, code, element, what)

    def physics(self, code: str, element: str, what: str) -> None:
        self.error(URDFPhysicsError, code, element, what)

    def warn(self, code: str, element: str, what: str) -> None:
        self.findings.append(
            Finding("warning", code, element, f"{self.source}: {element}: {what}", None)
        )

    def info(self, code: str, element: str, what: str) -> None:
        self.findings.append(
            Finding("info", code, element, f"{self.source}: {element}: {what}", None)
        )

    @contextlib.contextmanager
    def guarded(self, check: str) -> Iterator[None]:
        """Run a check whose crash is a bug in mrms: reported as an ``internal-error``
        finding ("the {check} failed"), so the file never passes unchecked."""
        try:
            yield
        except Exception as exc:
            _log.exception("internal error in the %s of %s", check, self.source)
            self.error(URDFError, "internal-error", "file",
                       f"the {check} failed ({type(exc).__name__}); this is a bug in mrms")

    def has(self, *codes: str) -> bool:
        return any(f.code in codes for f in self.findings)
