"""The exceptions latchopt raises on purpose. Each message is one line naming what is wrong.

``InputError`` and its subclasses are bad input (a design field, a spec key, a CLI value): the
command line reports them as one line and exits with status 2. ``RunError`` is a run directory
that cannot be used as asked. ``IntegrationError`` is a simulation the integrator could not
finish.
"""

from __future__ import annotations

__all__ = ["LatchoptError", "InputError", "DesignError", "SpecError", "RunError", "IntegrationError"]


class LatchoptError(Exception):
    """Base of every error latchopt raises deliberately."""


class InputError(LatchoptError, ValueError):
    """Bad input; the message names the field, the value and (where there is one) the file."""


class DesignError(InputError):
    """A design field is missing, unknown or outside its physical range."""


class SpecError(InputError):
    """A problem or run spec is invalid. The message names the file and the key."""


class RunError(LatchoptError, RuntimeError):
    """A run directory cannot be used as asked; the message says what to do."""


class IntegrationError(LatchoptError, RuntimeError):
    """The integrator could not finish a simulation (step budget or step size exhausted)."""
