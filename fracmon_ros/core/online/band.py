"""The automatic band of one plan, searched once and spread over the estimates.

The search (:func:`~fracmon_ros.core.identification.auto_band.band_search`, some forty window
fits) runs on the first window of a plan's lines, ``band_fits_per_estimate`` fits with each
estimate (0: all at once), so it never stalls the stream; its choice is reported with every
later estimate (the fit itself stays on all excited lines).
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from fracmon_ros.core.errors import DATA_FAILURES
from fracmon_ros.core.identification.auto_band import BandChoice, band_search
from fracmon_ros.core.identification.fit import fit_fractional_model
from fracmon_ros.core.measurement.frf import FrequencyResponse
from fracmon_ros.core.online.config import BandSettings, FitSettings

__all__ = ["AutoBand"]


class AutoBand:
    """The automatic band of the current lines (module docstring)."""

    def __init__(self) -> None:
        self.choice: BandChoice | None = None
        """The band found (None: not yet, none, or the search failed)."""
        self._tried = False
        self._search: Generator[None, None, BandChoice] | None = None

    def reset(self) -> None:
        """New lines: search again on the next window."""
        self.choice, self._tried, self._search = None, False, None

    def advance(self, frf: FrequencyResponse, w: np.ndarray, g: np.ndarray,
                settings: BandSettings, fit: FitSettings) -> bool:
        """Go on with the search (started on this window if it has not been).

        Parameters
        ----------
        frf
            The window's response (its coherence, when it has one, weighs the search).
        w, g
            Its lines (rad/s) and complex response.
        settings
            Whether to search, and how many window fits per call.
        fit
            The order grid of the window fits.

        Returns
        -------
        bool
            True when the search failed on this window's data (it is not tried again for
            these lines).
        """
        if not settings.auto_band or (self._tried and self._search is None):
            return False
        if not self._tried:
            self._tried = True
            options = fit.options()

            def fit_band(wb, gb):
                return fit_fractional_model(wb, gb, **options)

            self._search = band_search(w, g, coherence=getattr(frf, "coherence", None),
                                       fit=fit_band)
        steps = settings.band_fits_per_estimate if settings.band_fits_per_estimate > 0 else None
        try:
            with np.errstate(all="ignore"):
                while steps is None or steps > 0:
                    next(self._search)
                    steps = None if steps is None else steps - 1
        except StopIteration as done:
            self.choice, self._search = done.value, None
        except DATA_FAILURES:
            self.choice, self._search = None, None
            return True
        return False
