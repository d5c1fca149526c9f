"""The exceptions of the science core: what went wrong, so a caller can tell data from bugs.

Three kinds of failure a caller may expect, all below :class:`FracmonError`:

* :class:`InputDataError` — the data are unusable (NaN, wrong shapes, too few points, …);
* :class:`ConfigurationError` — a setting or specification is invalid (a bad damage spec, a
  negative resolution, an unknown network, …);
* :class:`NumericalError` — a computation failed on valid input (a singular system, no
  convergence).

All three are ``ValueError`` subclasses, as the core raised ``ValueError`` for all of them
before, so ``except ValueError`` callers keep working.  Anything else out of the core (a
``TypeError``, a ``KeyError``, …) is a programming error: the online monitor counts only
:data:`DATA_FAILURES` as failed fits and lets the rest propagate, and the ``fracmon`` command
line reports a :class:`FracmonError` in one line but shows the traceback of anything else.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FracmonError", "InputDataError", "ConfigurationError", "NumericalError",
           "DATA_FAILURES"]


class FracmonError(Exception):
    """Base of the fracmon_ros exceptions a caller is expected to handle; the message names
    the input (or setting) and what is wrong with it."""


class InputDataError(FracmonError, ValueError):
    """The data are unusable: non-finite values, wrong shapes or lengths, too few points."""


class ConfigurationError(FracmonError, ValueError):
    """A setting or specification is invalid: out of range, malformed, or unknown."""


class NumericalError(FracmonError, ValueError):
    """A computation failed on valid input: a singular system, no convergence.

    A ``ValueError`` rather than an ``ArithmeticError``: the core raised ``ValueError`` here
    before (so ``except ValueError`` callers keep working), and numpy's own
    ``LinAlgError`` for the same kind of failure is a ``ValueError`` too.
    """


DATA_FAILURES: tuple[type[Exception], ...] = (InputDataError, NumericalError,
                                              np.linalg.LinAlgError, FloatingPointError)
"""What processing measured data may raise without a bug: unusable data, or a computation that
failed on them (numpy's ``LinAlgError`` and ``FloatingPointError`` where they arise in numpy)."""
